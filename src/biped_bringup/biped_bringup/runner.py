"""`biped run`: a scenario on the real node graph, recorded, then measured (``report``). No rclpy here.

The ROS client that publishes the commands (:class:`RunClient`) lives in the shell, ``cli.py``; the launcher
starts the nodes as separate processes from the install space, each with ``--params-file
src/biped_bringup/config/<node>.yaml`` (the installed share copy when present) plus the scenario's overrides
(:func:`build_specs`).

:func:`run` writes ``DIR/scenario.yaml`` (resolved) and ``DIR/terrain.yaml``, runs a :class:`GraphSession`
(recorder, controller, sim, wait, stop; see there for the order and why), then :func:`report.report` computes
``DIR/metrics.json`` and ``DIR/plots/*.png`` from the bag, the same code ``biped report`` runs. The client
publishes the command profile and the posture as samples stamped with the sim time from which each applies,
every CMD_STEP_MS of sim time and CMD_LEAD_MS ahead of the sim time, on /cmd_vel_stamped and
/posture_cmd_stamped (in lockstep the MPC node waits for the samples of each MPC tick, so a run does not
depend on when a message arrives); the run ends when the sim reports ``done`` (its ``duration``
parameter) or a fall. The recorder stores the scenario in the bag's metadata (custom_data
``biped.scenario``, ``biped.sync``, ``biped.scenario_name``), which is how ``report`` knows the commanded
profile.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import yaml
from biped_core.authority import KEY_ENV, new_key
from biped_core.ticks import seconds_to_tick
from biped_mpc.params import CONTROLLER_NODES

from biped_bringup.config_files import node_config, params_files
from biped_bringup.launcher import Launcher, NodeSpec, Running, describe_exit
from biped_bringup.report import report, summary_table
from biped_bringup.scenario import Scenario, load_scenario

CMD_STEP_MS = 10  # ms of sim time between the client's stamped samples (a divisor of the 30 ms MPC period)
CMD_LEAD_MS = 1000  # ms: the client publishes the profile this far ahead of the sim time it knows ...
# ms: ... and this much of it at its start, before it knows any (the sim may step before the client's
# subscription is discovered: a 300 ms start window once ran out at tick 330)
CMD_START_MS = 2000
# what the controller nodes publish: the sim starts once the client sees a publisher of each
CONTROLLER_TOPICS = ("/state_estimate", "/foot_wrenches", "/gait_state", "/mpc/diagnostics", "/joint_command")
FIRST_DISCOVERY_S = 20.0  # s wall, longest wait for the client to discover the first processes' nodes
CONTROLLER_DISCOVERY_S = 30.0  # s wall, longest wait for the controller's publishers
STOPPED_S = 5.0  # s wall a node's process may stay stopped (SIGSTOP) before the run is stopped as faulty
STALL_S = 20.0  # s wall without any sim progress once it has started (above a few lockstep timeouts)
START_S = 90.0  # s wall the sim may stay at tick 0 (discovery) once wait() began
# what --respawn restarts (controller_container: the composed controller nodes, `biped run --compose`)
RESPAWNABLE = ("estimator_node", "mpc_node", "lowlevel_node", "controller_container")
MAX_RESPAWNS = 3  # per node and run
# `biped run --compose [NODES]`: these run in one process, biped_mpc's controller_container
# (biped_mpc.container); without NODES all three
COMPOSED_NODES = CONTROLLER_NODES


class RunClient(Protocol):
    """The ROS side of a run (implemented in cli.py): publishes the scenario's commands following the sim
    time."""

    def start(self, scenario: Scenario) -> None: ...
    def poll(self) -> None: ...
    def sim_time(self) -> float: ...
    def fell(self) -> bool: ...
    def done(self) -> bool: ...
    def node_names(self) -> list[str]: ...
    def publisher_count(self, topic: str) -> int: ...
    def close(self) -> None: ...


def _files(node: str) -> tuple[str, ...]:
    """The params files a node is started with: config/shared.yaml, then config/<node>.yaml."""
    return tuple(str(p) for p in params_files(node))


def build_specs(scenario: Scenario, out: Path, sync: str, video: bool,
                foxglove_port: int | None = None,
                use_sim_time: bool = False) -> tuple[list[NodeSpec], list[NodeSpec]]:
    """(recorder specs, graph specs) for the launcher; foxglove_port: also foxglove_node (the live view,
    biped_bringup.foxglove_node) serving that port, last among the graph's nodes. use_sim_time: the
    controller nodes' ROS clock follows /clock. Off by default: nothing of theirs reads that clock (their
    ticks and every stamp they publish, /diagnostics included, come from the sim's header stamps; their
    wall timers run on the steady clock; rosout stamps are wall time either way), and each subscription
    costs the sim one more /clock delivery per tick (README "Cost")."""
    mpc_dt = node_config("mpc_node").planner.mpc.dt
    if seconds_to_tick(mpc_dt) % CMD_STEP_MS:  # every MPC tick must have its own stamped sample
        raise ValueError(f"mpc_dt {mpc_dt} s is not a multiple of the command step {CMD_STEP_MS} ms")
    terrain_file = ""
    if scenario.terrain:
        terrain_file = str((out / "terrain.yaml").resolve())
        Path(terrain_file).write_text(yaml.safe_dump(dict(scenario.terrain), sort_keys=False))
    custom = {"biped.scenario": yaml.safe_dump(scenario.to_dict(), sort_keys=False), "biped.sync": sync,
              "biped.scenario_name": scenario.name}
    rec = NodeSpec("biped_bringup", "recorder_node", params_files=_files("recorder_node"),
                   overrides={"bag_path": str((out / "bag").resolve()), "custom_data": json.dumps(custom)})
    sim_over = {"sync": sync, "terrain_file": terrain_file, "seed": scenario.seed,
                "min_state_subscribers": 2,  # the estimator and the recorder: the bag starts at tick 0
                "wait_for_nodes": "estimator_node,recorder_node",  # those two, not the live view
                "pushes": json.dumps([p.as_dict() for p in scenario.pushes]) if scenario.pushes else "",
                "duration": scenario.duration}
    if video:
        sim_over["render_video"] = str((out / "video.mp4").resolve())
    sim_time = {"use_sim_time": True} if use_sim_time else {}
    graph = [  # the sim first: in lockstep it holds at tick 0 until the controller answers
        NodeSpec("biped_sim", "sim_node", params_files=_files("sim_node"), overrides=sim_over,
                 on_exit="stop"),
        NodeSpec("biped_mpc", "estimator_node", params_files=_files("estimator_node"),
                 overrides={"sync": sync, "use_ground_truth": scenario.estimator == "ground_truth",
                            **sim_time}),
        NodeSpec("biped_mpc", "mpc_node", params_files=_files("mpc_node"),
                 overrides={"model": scenario.model, "gait": scenario.gait,
                            "scripted_commands": sync == "lockstep", "sync": sync, **sim_time}),
        NodeSpec("biped_mpc", "lowlevel_node", params_files=_files("lowlevel_node"),
                 overrides={"sync": sync, **sim_time}),
    ]
    if foxglove_port is not None:  # draws the model the sim runs: the same terrain file
        graph.append(NodeSpec("biped_bringup", "foxglove_node", params_files=_files("foxglove_node"),
                              overrides={"port": foxglove_port, "terrain_file": terrain_file}))
    return [rec], graph


class _Interrupted(Exception):
    """SIGINT/SIGTERM arrived while a run was starting or running (raised by :class:`_SignalGuard`)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _SignalGuard:
    """SIGINT/SIGTERM handling of a whole run, so that no node process outlives ``biped run``.

    Without it a SIGTERM during start-up (e.g. while waiting for the sim's topics) ended the Python process
    at once: no ``finally`` ran, and the recorder and sim, each in its own session, were left as orphans.
    Inside ``with guard:`` (main thread only) the first signal raises :class:`_Interrupted` in the main
    thread, except inside ``guard.critical()`` blocks (``Launcher.start``: a child forked but not yet in its
    launcher's list could not be stopped), where it is raised at the end of the block, and after
    ``guard.stopping()`` (the final stop of every node), where it is only noted. ``Launcher.wait`` installs
    its own handlers meanwhile (and reports the signal as exit code 128+signal).
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._critical = 0
        self._stopping = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _SignalGuard:
        import threading

        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def _handler(self, signum: int, _frame: Any) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if first and self._critical == 0 and not self._stopping:
            raise _Interrupted(signum)

    @contextmanager
    def critical(self) -> Iterator[None]:
        self._critical += 1
        try:
            yield
        finally:
            self._critical -= 1
        if self._critical == 0 and self.signum is not None and not self._stopping:
            raise _Interrupted(self.signum)

    def stopping(self) -> None:
        self._stopping = True

@dataclass(frozen=True)
class Fault:
    """Why a run was stopped early: the node, what happened to it (e.g. "killed by SIGKILL", "stopped
    (SIGSTOP) for 1.0 s", "exit code 1"), and the sim time (s) the supervisor noticed it at."""

    node: str
    cause: str
    sim_time_s: float

    def line(self) -> str:
        return f"run: node {self.node} {self.cause} at sim t = {self.sim_time_s:.3f} s: stopping the run"

    def as_dict(self) -> dict[str, Any]:
        return {"node": self.node, "cause": self.cause, "sim_time_s": round(self.sim_time_s, 3)}


class GraphSession:
    """One run of the node graph, started in the order its lockstep needs, supervised and stopped.

    ``start(scenario)``:
    1. the ``first`` processes (the recorder; the graph benchmark's probe): they must see tick 0, so they
       start first, and the client waits (at most FIRST_DISCOVERY_S) until it has discovered their nodes;
    2. the client (publishes the scenario's commands, follows the sim's /diagnostics and /sim/events);
    3. the ``controller`` nodes (idle: no state yet); the client waits (at most CONTROLLER_DISCOVERY_S)
       until it sees a publisher of every CONTROLLER_TOPICS topic, and so, very likely, the recorder too;
    4. the ``sim``: in lockstep it holds at tick 0 until both the estimator and the recorder (or probe) match
       /joint_states (``min_state_subscribers`` = 2), so the bag starts at tick 0 on every topic.
    ``wait()``: until the client reports ``done`` or a fall, the sim exits, a node faults, SIGINT/SIGTERM, or
    ``timeout_s`` s wall; then the sim and the controller are stopped. A fault (``self.fault``, one line
    naming the node): any node's process exits (the recorder's too), or stays stopped (SIGSTOP) for
    STOPPED_S s, or the sim time does not advance for STALL_S s wall (START_S at tick 0). With
    ``respawn`` a controller node (RESPAWNABLE) that exits is started again instead, at most MAX_RESPAWNS
    times (``self.respawns``). ``stop()`` (idempotent; also on leaving
    ``with``): the controller, the sim, then after 0.5 s (the last messages reach the recorder) the first
    processes, and the client is closed. ``run(scenario)`` = start + wait + stop, returning the exit code.

    Inside ``with session:`` (main thread) SIGINT/SIGTERM in any phase stop every node started so far (see
    :class:`_SignalGuard`); ``run`` then returns 128 + signal. Exit codes: 0 the run completed (a fall is a
    result), 1 a node failed or ``timeout_s`` passed, 128+signal interrupted.
    """

    def __init__(self, client: RunClient, first: Sequence[NodeSpec], controller: Sequence[NodeSpec],
                 sim: Sequence[NodeSpec], logs: Path, echo: Callable[[str], None] = print,
                 launcher_echo: Callable[[str], None] | None = None, progress: bool = True,
                 respawn: bool = False) -> None:
        """logs: the launchers' log directory; echo: where the session's messages go (the progress line
        every second of wall time when ``progress``); launcher_echo: the launchers' (None: stderr);
        respawn: restart a controller node that exits (class docstring)."""
        self.client = client
        self.logs = Path(logs)
        self.echo = echo
        self.progress = progress
        self._specs = (list(first), list(controller), list(sim))
        self._launcher_echo = launcher_echo
        self.first: Launcher | None = None
        self.controller: Launcher | None = None
        self.sim: Launcher | None = None
        self.failed: str | None = None  # the node whose exit failed the run
        self.fault: Fault | None = None  # why the run was stopped early (class docstring)
        self.respawn = respawn
        self.respawns: dict[str, int] = {}  # node -> times restarted
        self.timed_out = False
        self._guard = _SignalGuard()
        self._client_started = False
        self._stopped = False
        self._duration = 0.0
        self._wall0 = time.monotonic()

    def __enter__(self) -> GraphSession:
        self._guard.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.stop()
        finally:
            self._guard.__exit__()

    @property
    def signum(self) -> int | None:
        """The first SIGINT/SIGTERM that arrived inside ``with session:``, or None."""
        return self._guard.signum

    def _launcher(self, specs: Sequence[NodeSpec]) -> Launcher:
        return Launcher(specs, out_dir=self.logs, echo=self._launcher_echo)

    def start(self, scenario: Scenario) -> None:
        """Steps 1-4 of the class docstring."""
        first_specs, ctrl_specs, sim_specs = self._specs
        self._duration, self._wall0 = scenario.duration, time.monotonic()
        self.logs.mkdir(parents=True, exist_ok=True)
        client = self.client
        with self._guard.critical():
            self.first = self._launcher(first_specs)
            self.first.start()
        self._client_started = True
        client.start(scenario)
        names = {s.node_name or s.executable for s in first_specs}
        deadline = time.monotonic() + FIRST_DISCOVERY_S
        while not names <= set(client.node_names()) and time.monotonic() < deadline:
            client.poll()
            time.sleep(0.1)
        time.sleep(0.5)
        with self._guard.critical():
            self.sim = self._launcher(sim_specs)
            self.controller = self._launcher(ctrl_specs)
            self.controller.start()
        deadline = time.monotonic() + CONTROLLER_DISCOVERY_S
        while (min(client.publisher_count(t) for t in CONTROLLER_TOPICS) < 1 and time.monotonic() < deadline
               and all(r.proc.poll() is None for r in self.controller.running)):
            time.sleep(0.1)
        time.sleep(1.0)
        with self._guard.critical():
            self.sim.start()

    def wait(self, timeout_s: float | None = None) -> int:
        """Supervise the started graph (class docstring); returns 0, 1 or 128+signal."""
        assert self.sim is not None and self.controller is not None, "wait() before start()"
        client, ctrl, sim = self.client, self.controller, self.sim
        last = 0.0
        sim_start: tuple[float, float] | None = None
        progress = (-1.0, time.monotonic())  # (sim time, wall time it was first seen)
        t_end = None if timeout_s is None else time.monotonic() + timeout_s

        def until() -> bool:
            nonlocal last, sim_start, progress
            client.poll()
            now = time.monotonic()
            ts = client.sim_time()
            if self.progress and now - last >= 1.0:
                last = now
                if sim_start is None and ts > 0:
                    sim_start = (now, ts)
                s0 = sim_start
                rtf = (ts - s0[1]) / (now - s0[0]) if s0 and now > s0[0] else 0.0
                self.echo(f"  sim t = {ts:6.2f} / {self._duration:.2f} s   real-time factor {rtf:5.2f}"
                          f"   wall {now - self._wall0:6.1f} s")
            if ts != progress[0]:
                progress = (ts, now)
            elif now - progress[1] > (STALL_S if ts > 0 else START_S):
                self.fault = Fault("sim_node", f"made no progress for {STALL_S:.0f} s wall", ts)
            if self.fault is None:
                self.fault = self._check_nodes(now, ts)
            if t_end is not None and now >= t_end:
                self.timed_out = True
            return client.fell() or client.done() or self.fault is not None or self.timed_out

        code = sim.wait(until=until)
        if code > 128:
            self.echo(f"run: {signal.Signals(code - 128).name}, stopping all nodes")
        elif sim.failed and self.fault is None:
            r = sim.running[0]
            self.fault = Fault(sim.failed, describe_exit(r.returncode), client.sim_time())
        ctrl.stop()
        if client.fell():
            self.echo(f"  fall at sim t = {client.sim_time():.2f} s")
        if code <= 128 and self.fault is not None:
            code = 1
            self.failed = self.fault.node
            self.echo(self.fault.line())
            self.echo(f"run: logs in {self.logs}")
        elif code == 0 and self.timed_out:
            code = 1
            self.echo(f"run: neither done nor a fall within {timeout_s} s wall; logs in {self.logs}")
        return code

    def _check_nodes(self, now: float, sim_time: float) -> Fault | None:
        """A fault of the recorder (first) or controller processes: an exit (respawned instead when that is
        on and allowed) or a stop (SIGSTOP) of STOPPED_S s; the sim's exit is its launcher's (wait)."""
        assert self.controller is not None and self.sim is not None
        launchers = [x for x in (self.first, self.controller, self.sim) if x is not None]
        for launcher in launchers[:-1]:
            r = launcher.poll_exited()
            if r is None:
                continue
            if launcher is self.controller and self._respawn(r, sim_time):
                continue
            return Fault(r.spec.name, describe_exit(r.returncode), sim_time)
        for launcher in launchers:
            stopped = launcher.stopped(STOPPED_S, now)
            if stopped:
                return Fault(stopped[0].spec.name, f"stopped (SIGSTOP) for {STOPPED_S:.1f} s", sim_time)
        return None

    def _respawn(self, r: Running, sim_time: float) -> bool:
        """Restart the exited controller node ``r`` if respawn is on and it may be (True), else False."""
        name = r.spec.name
        n = self.respawns.get(name, 0)
        if not self.respawn or name not in RESPAWNABLE or n >= MAX_RESPAWNS:
            return False
        assert self.controller is not None
        self.echo(f"run: node {name} {describe_exit(r.returncode)} at sim t = {sim_time:.3f} s: "
                  f"respawning it ({n + 1} of at most {MAX_RESPAWNS})")
        self.controller.restart(name)
        self.respawns[name] = n + 1
        return True

    def stop(self) -> None:
        """Stop every node started so far and close the client (class docstring); idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._guard.stopping()  # from here a signal is only noted: the stop must not be abandoned half-way
        for launcher in (self.controller, self.sim):
            if launcher is not None:
                launcher.stop()
        if self.first is not None:
            time.sleep(0.5)  # the last messages reach the recorder
            self.first.stop()
        if self._client_started:
            self.client.close()

    def run(self, scenario: Scenario, timeout_s: float | None = None) -> int:
        """start + wait + stop (use inside ``with session:``); returns 0, 1 or 128+signal."""
        code = 1
        try:
            self.start(scenario)
            code = self.wait(timeout_s)
        except _Interrupted as e:
            self.echo(f"run: {signal.Signals(e.signum).name}, stopping all nodes")
            code = 128 + e.signum
        finally:
            self.stop()
        if code == 0 and self.signum is not None:
            code = 128 + self.signum
        return code


def realtime_overrides(rtf: float) -> dict[str, dict[str, Any]]:
    """Node overrides of a realtime run at `rtf` sim s per wall s (< 1: slowed down): the sim's
    real_time_factor, and the low level's wall-time state watchdog stretched by 1/rtf (its 50 ms stay
    50 ms of sim time). {} at 1."""
    if rtf == 1.0:
        return {}
    if not 0.01 <= rtf <= 1.0:
        raise ValueError(f"real-time factor {rtf}: allowed [0.01, 1]")
    state_timeout = node_config("lowlevel_node").state_timeout
    return {"sim_node": {"real_time_factor": rtf}, "lowlevel_node": {"state_timeout": state_timeout / rtf}}


def scenario_session(scenario: Scenario, out: Path, client: RunClient, sync: str = "lockstep",
                     video: bool = False, echo: Callable[[str], None] = print,
                     overrides: Mapping[str, Mapping[str, Any]] | None = None,
                     foxglove_port: int | None = None, respawn: bool = False,
                     discovery: str = "localhost", compose: Sequence[str] = (),
                     record_in_sim: bool = False) -> GraphSession:
    """The session ``biped run`` runs for ``scenario``: recorder first, then estimator, MPC and low level,
    then the sim (:func:`build_specs`), logs in ``out/logs`` (the launchers' own lines in
    ``out/logs/launcher.log``). overrides: {node name: {parameter: value}} over build_specs' (tests);
    foxglove_port: also the live view (build_specs); respawn: GraphSession's; discovery: the nodes'
    ROS_AUTOMATIC_DISCOVERY_RANGE (DISCOVERY_RANGES); compose: these nodes in one process
    (composed_specs; () none); record_in_sim: the recorder inside the sim's process (recorder_in_sim)."""
    # the client knows the sim time from the sim's /diagnostics (cli.RosRunClient) and publishes the command
    # profile CMD_LEAD_MS ahead of it: the sim must report at least twice per lead
    diagnostics_period = node_config("sim_node", (overrides or {}).get("sim_node")).diagnostics_period
    if diagnostics_period > CMD_LEAD_MS / 2000.0:
        raise ValueError(f"sim_node.diagnostics_period {diagnostics_period} s: biped run needs at most "
                         f"{CMD_LEAD_MS / 2000.0} s (its client follows the sim time on /diagnostics)")
    rec_specs, graph_specs = build_specs(scenario, out, sync, video, foxglove_port)
    if compose:
        graph_specs = composed_specs(graph_specs, compose)
    if record_in_sim:
        rec_specs, graph_specs = recorder_in_sim(rec_specs, graph_specs)
    if overrides:
        rec_specs = [with_overrides(s, overrides) for s in rec_specs]
        graph_specs = [with_overrides(s, overrides) for s in graph_specs]
    env = discovery_env(discovery)
    rec_specs = [_with_env(s, env) for s in rec_specs]
    # the run's key (biped_core.authority): its nodes sign and check the controlled topics with it
    run_env = {**env, KEY_ENV: new_key()}
    graph_specs = [_with_env(s, run_env) for s in graph_specs]
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)

    def quiet(s: str) -> None:
        with (logs / "launcher.log").open("a") as f:
            f.write(s + "\n")

    return GraphSession(client, rec_specs, graph_specs[1:], graph_specs[:1], logs=logs, echo=echo,
                        launcher_echo=quiet, respawn=respawn)


# `biped run --discovery`: ROS_AUTOMATIC_DISCOVERY_RANGE of the run's processes (rmw, ROS 2 Jazzy): only
# participants on this host (default), or the whole subnet (multicast), or what the environment says
DISCOVERY_RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET", "env": None}


def discovery_env(discovery: str) -> dict[str, str]:
    """The environment variables that give a run's processes the discovery range ``discovery``."""
    if discovery not in DISCOVERY_RANGES:
        raise ValueError(f"discovery: {discovery!r} is not one of {'|'.join(DISCOVERY_RANGES)}")
    value = DISCOVERY_RANGES[discovery]
    return {} if value is None else {"ROS_AUTOMATIC_DISCOVERY_RANGE": value}


def _with_env(spec: NodeSpec, env: Mapping[str, str]) -> NodeSpec:
    import dataclasses

    return dataclasses.replace(spec, env={**spec.env, **env}) if env else spec


def with_overrides(spec: NodeSpec, overrides: Mapping[str, Mapping[str, Any]]) -> NodeSpec:
    """`spec` with `overrides[its name]` over its overrides (a container: those of each composed node)."""
    import dataclasses

    if spec.composed:
        return dataclasses.replace(spec, composed=tuple(with_overrides(c, overrides) for c in spec.composed))
    return dataclasses.replace(spec, overrides={**spec.overrides, **overrides.get(spec.name, {})})


def compose_option(text: str) -> tuple[str, ...]:
    """The nodes of `--compose NODES` (comma-separated; "all": the three controller nodes), at least two,
    each a controller node; "none": () (one process per node). ValueError otherwise."""
    if text == "none":
        return ()
    names = CONTROLLER_NODES if text == "all" else tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONTROLLER_NODES]
    if bad or len(set(names)) < 2 or len(set(names)) != len(names):
        raise ValueError(f"--compose {text!r}: two or three different nodes of {','.join(CONTROLLER_NODES)} "
                         "(or 'all', or 'none')")
    return names


# biped run composes the controller unless told otherwise, in both sync modes: on the 2-core development
# machine the three controller processes answered too late to walk in realtime (walk_0p5 fell at 0.9 s, the
# command 8 ticks old at p50; README, "Realtime on two cores"), and in lockstep the composed graph runs
# 1.4-1.7x faster than one process per node with the same results bit for bit (README, "Issue 12 on today's
# machine")
COMPOSE_DEFAULT = COMPOSED_NODES


def default_compose(compose: tuple[str, ...] | None) -> tuple[str, ...]:
    """--compose as given, or without the option (None) its default: the three controller nodes in one
    process (COMPOSE_DEFAULT)."""
    return COMPOSE_DEFAULT if compose is None else compose


def add_compose_argument(parser: Any) -> None:
    """`--compose [NODES]` on an argparse parser (biped run, bench graph, bench realtime): the parsed value is
    the tuple of nodes, checked when the command line is parsed; None without the option (default_compose
    then gives the default)."""
    import argparse

    def nodes(text: str) -> tuple[str, ...]:
        try:
            return compose_option(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    parser.add_argument("--compose", nargs="?", type=nodes, const=COMPOSED_NODES, default=None,
                        metavar="NODES",
                        help="run these controller nodes in one process (biped_mpc controller_container: the "
                             "same nodes and topics, fewer process wake-ups per tick; same results). Without "
                             "NODES all three; e.g. --compose estimator_node,lowlevel_node keeps the MPC in "
                             "its own process; --compose none: one process per node. Default: all three. "
                             "Put it after the scenario (or write --compose=NODES)")


def composed_specs(specs: Sequence[NodeSpec], nodes: Sequence[str] = COMPOSED_NODES) -> list[NodeSpec]:
    """build_specs' graph with `nodes` in one controller_container process (`biped run --compose`)."""
    from biped_bringup.launcher import compose

    return compose(specs, tuple(nodes), "biped_mpc", "controller_container", "controller_container")


def recorder_in_sim(rec_specs: Sequence[NodeSpec], graph_specs: Sequence[NodeSpec]
                    ) -> tuple[list[NodeSpec], list[NodeSpec]]:
    """build_specs' (recorder specs, graph specs) with the recorder in the sim's process, biped_bringup's
    sim_container (`--record-in-sim`): no recorder process; the container where the sim was (graph[0])."""
    from biped_bringup.launcher import compose

    sim = graph_specs[0]
    names = tuple(s.node_name or s.executable for s in (sim, *rec_specs))
    container = compose([sim, *rec_specs], names, "biped_bringup", "sim_container", "sim_container")
    return [], [*container, *graph_specs[1:]]


# biped run records inside the sim's process unless told otherwise, in both sync modes: in realtime on the
# 2-core development machine that gave the sim's steps fresher commands (within 2 ticks 0.93-0.96 against
# 0.78-0.90, README "Fewer copies per tick"), in lockstep a faster tick (README, "Issue 12 on today's
# machine")
RECORD_IN_SIM_DEFAULT = True


def default_record_in_sim(record_in_sim: bool | None) -> bool:
    """--record-in-sim / --no-record-in-sim as given, or without either (None) its default."""
    return RECORD_IN_SIM_DEFAULT if record_in_sim is None else record_in_sim


def add_record_in_sim_argument(parser: Any) -> None:
    """`--record-in-sim` / `--no-record-in-sim` on an argparse parser (biped run, bench graph, bench
    realtime): the parsed value is True, False, or None without either (default_record_in_sim decides)."""
    import argparse

    parser.add_argument("--record-in-sim", action=argparse.BooleanOptionalAction, default=None,
                        help="run the recorder inside the sim's process (biped_bringup sim_container): the "
                             "sim's messages reach it without a transport; the same bag. Default: on "
                             "(--no-record-in-sim: the recorder in its own process)")


def run(scenario_path: str | Path, out_dir: str | Path, client: RunClient, sync: str = "lockstep",
        video: bool = False, echo: Callable[[str], None] = print, plots: bool = True,
        timeout_s: float | None = None, video_size: tuple[int, int] | None = None,
        foxglove_port: int | None = None, respawn: bool = False, discovery: str = "localhost",
        overrides: Mapping[str, Mapping[str, Any]] | None = None, compose: Sequence[str] = (),
        record_in_sim: bool = False) -> int:
    """Run one scenario (module docstring) and report it. Returns 0 when the run completed (a fall is a
    result), 1 when a node faulted (or ``timeout_s`` s wall passed), 128+signal when interrupted
    (SIGINT/SIGTERM in any phase: every node started so far is stopped before returning). After a fault,
    or with respawns, metrics.json is still written from the bag up to the end (fault_report.run_summary).
    video_size: (width, height) px of video.mp4 (None: sim_node's render_width/height, 640x480).
    foxglove_port: with the live view (foxglove_node) serving that port. respawn: restart a controller node
    that dies (GraphSession); discovery: ``localhost`` (default: only processes on this host take part),
    ``subnet`` or ``env`` (ROS_AUTOMATIC_DISCOVERY_RANGE as set). overrides: {node: {parameter: value}}
    over the params files (scenario_session's; tests). compose: these nodes in one process (e.g.
    COMPOSED_NODES, all three, or ("estimator_node", "lowlevel_node"); composed_specs; the results are the
    same); record_in_sim: the recorder inside the sim's process (recorder_in_sim; the same bag)."""
    if sync not in ("lockstep", "realtime"):
        raise ValueError(f"sync: {sync!r} is not one of lockstep|realtime")
    scenario = load_scenario(scenario_path)
    out = Path(out_dir)
    if (out / "bag").exists():
        raise FileExistsError(f"{out / 'bag'} exists: choose a new --out directory")
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    size: dict[str, dict[str, Any]] = ({"sim_node": {"render_width": video_size[0],
                                                      "render_height": video_size[1]}}
                                        if video and video_size else {})
    extra = overrides or {}
    node_overrides = {n: {**size.get(n, {}), **extra.get(n, {})} for n in {*size, *extra}}
    env = discovery_env(discovery)
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the client (this process) discovers in the same range as the nodes
    try:
        with scenario_session(scenario, out, client, sync, video, echo, overrides=node_overrides or None,
                              foxglove_port=foxglove_port, respawn=respawn, discovery=discovery,
                              compose=compose, record_in_sim=record_in_sim) as session:
            code = session.run(scenario, timeout_s)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if session.fault is not None or session.respawns:
        from biped_bringup.fault_report import run_summary

        fault = session.fault.as_dict() if session.fault is not None else None
        run_summary(out, code, fault, session.respawns, plots=plots, echo=echo)
        return code
    if code != 0:
        return code
    m = report(out / "bag", out, plots=plots)
    echo(summary_table(m))
    video_note = f", {out / 'video.mp4'}" if video else ""
    echo(f"wrote {out / 'metrics.json'}, {out / 'bag'}, {out / 'plots'}{video_note}")
    return 0
