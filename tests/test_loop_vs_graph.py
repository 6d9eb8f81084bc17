"""System test: the same cores give the same trajectory in a plain loop and in the node graph.

1. ``biped run tests/scenarios/<scenario>.yaml`` (the real multi-process graph in lockstep, own
   ROS_DOMAIN_ID; conftest.py's ``graph_run``) records /joint_states, /state_estimate, /foot_wrenches and
   /joint_command in the bag; walking (not standing) so the estimator's contact timing from /gait_state
   matters. Two scenarios: walk_in_place_1p5 (a constant zero command) and walk_ramp_turn_1p5 (command and
   posture change), which holds only because the runner's commands are stamped and mpc_node waits for those
   of each MPC tick (/cmd_vel_stamped, /posture_cmd_stamped); the second also with the estimator, MPC and
   low level composed in one process (``biped run --compose``, biped_mpc.container) and with the estimator
   and low level only, and composed with the recorder inside the sim's process
   (``--record-in-sim``, biped_bringup.sim_container): which process a node runs in must not change a bit.
   A third, random_stairs_short (1 s onto random stairs), checks the feet's contact switches:
   /foot_switches from the sim, joined by tick in the estimator, passed on in /state_estimate to the low
   level, whose late reach changes the torques from tick 900 on (against the same run without it);
   walk_in_place_1p5 runs once without switches (`NO_SWITCHES`: /state_estimate's foot_switch empty, no
   late reach).
2. ``biped_bringup.loop_runner.run_scenario_loop`` (what ``biped loop`` and the sweeps run): the simulator
   and controller cores in a plain loop, configured from the same parameter files
   (src/biped_bringup/config/*.yaml), with its observer comparing each tick with the bag.
3. Tick by tick (ticks 0 .. n-1: the observer runs before each step, so the bag's final state n is not
   compared), every joint position/velocity, state estimate, MPC wrench and joint torque agrees to 1e-9
   (in practice bit for bit: every message field is float64). On a mismatch the failure names the first
   quantity and tick that differ, which localises the culprit (sim -> estimator -> MPC -> low level).

The lockstep must have held for the comparison to mean anything: no sim lockstep timeout, no estimator
gait-wait timeout, no low-level plan-wait timeout and no mpc_node wait for stamped commands that timed out
(each would make the graph step on stale data).
Skipped ONLY when the executables are not installed (make setup not run). ~25 s wall (graph) + ~6 s (loop).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from installed import ROOT, requires_install

# the robot without contact switches (and so without the late reach), as node overrides (graph and loop)
NO_SWITCHES = {"sim_node": {"foot_switches": False}, "estimator_node": {"foot_switches": False},
               "lowlevel_node": {"foot_switches": False, "late_extend_speed": 0.0}}
ALL = ("estimator_node", "mpc_node", "lowlevel_node")
# (scenario, the nodes composed in one process: () separate processes, node overrides, the recorder in the
# sim's process)
RUNS = [("walk_in_place_1p5", (), {}, False), ("walk_in_place_1p5", (), NO_SWITCHES, False),
        ("walk_ramp_turn_1p5", (), {}, False), ("walk_ramp_turn_1p5", ALL, {}, False),
        ("walk_ramp_turn_1p5", ("estimator_node", "lowlevel_node"), {}, False),
        ("walk_ramp_turn_1p5", ALL, {}, True), ("random_stairs_short", (), {}, False)]
pytestmark = requires_install()

ATOL = 1e-9
TOPICS = ["/joint_states", "/state_estimate", "/foot_wrenches", "/joint_command", "/sim/events",
          "/diagnostics"]


def _tick(m) -> int:
    return m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000


def _v(v) -> list[float]:
    return [v.x, v.y, v.z]


def first_by_tick(msgs, key, value) -> dict[int, np.ndarray]:
    """tick -> value of the first message of that tick (state 0 is re-published until the first command)."""
    out: dict[int, np.ndarray] = {}
    for _, m in msgs:
        out.setdefault(int(key(m)), np.asarray(value(m), float))
    return out


@pytest.fixture(scope="module", params=RUNS,
                ids=[f"{n}{'-' + '+'.join(c) if c else ''}{'-no_switches' if o else ''}"
                     f"{'-record_in_sim' if r else ''}" for n, c, o, r in RUNS])
def graph_bag(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory,
              graph_run) -> tuple[dict, dict, Path, dict]:
    from biped_bringup.bagio import read_bag

    name, composed, overrides, record_in_sim = request.param
    scenario = ROOT / "tests/scenarios" / f"{name}.yaml"
    r = graph_run(scenario, tmp_path_factory.mktemp("loop_vs_graph") / "r", compose=composed,
                  overrides=overrides or None, record_in_sim=record_in_sim)
    assert r.code == 0, r.output[-3000:]
    logs = {p.name for p in (r.out / "logs").glob("*.log")}  # one log per process the launcher started
    assert ("controller_container.log" in logs) is bool(composed), logs
    sim_logs = {"sim_container.log"} if record_in_sim else {"sim_node.log", "recorder_node.log"}
    other = {"sim_container.log", "sim_node.log", "recorder_node.log"} - sim_logs
    assert sim_logs <= logs and not other & logs, logs
    separate = {"estimator_node", "mpc_node", "lowlevel_node"} - set(composed)
    assert {f"{n}.log" for n in separate} <= logs and not {f"{n}.log" for n in composed} & logs, logs
    return read_bag(r.out / "bag", topics=TOPICS), r.metrics, scenario, overrides


def test_lockstep_held(graph_bag: tuple[dict, dict, Path, dict]) -> None:
    bag, metrics, _, _ = graph_bag
    assert metrics["fell"] is False
    events = [json.loads(m.data) for _, m in bag["/sim/events"]]
    assert not [e for e in events if e.get("event") == "timeout"], f"sim lockstep timeouts: {events}"
    last: dict[str, dict[str, str]] = {}
    for _, arr in bag["/diagnostics"]:
        for st in arr.status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
    assert last["estimator_node"]["gait_timeouts"] == "0", last["estimator_node"]
    assert last["lowlevel_node"]["plan_timeouts"] == "0", last["lowlevel_node"]
    assert last["mpc_node"]["scripted_timeouts"] == "0", last["mpc_node"]
    sim = next(v for k, v in last.items() if k.startswith("sim_node"))
    assert sim["timeouts"] == "0" and sim["refused_commands"] == "0" and sim["stale_commands"] == "0", sim


def test_plain_loop_matches_graph_tick_by_tick(graph_bag: tuple[dict, dict, Path, dict]) -> None:
    from biped_bringup.loop_runner import run_scenario_loop
    from biped_bringup.scenario import load_scenario

    bag, _, scenario, overrides = graph_bag
    scen = load_scenario(scenario)
    n = round(scen.duration * 1000)
    js_q = first_by_tick(bag["/joint_states"], _tick, lambda m: m.position)
    js_dq = first_by_tick(bag["/joint_states"], _tick, lambda m: m.velocity)
    est = first_by_tick(bag["/state_estimate"], lambda m: m.tick,
                        lambda m: [m.pose.position.x, m.pose.position.y, m.pose.position.z,
                                   *_v(m.linear_velocity), *_v(m.angular_velocity)])
    fw = first_by_tick(bag["/foot_wrenches"], lambda m: m.tick,
                       lambda m: [x for f in m.feet for x in (*_v(f.force), *_v(f.moment))])
    jc = first_by_tick(bag["/joint_command"], lambda m: m.tick, lambda m: m.effort)
    switch = first_by_tick(bag["/state_estimate"], lambda m: m.tick, lambda m: m.foot_switch)
    # the sim is discovered before the controller starts, so its topics are complete from tick 0; the
    # controller's topics may start a little late in the recorder (see test_report_system)
    assert set(js_q) == set(range(n + 1)), sorted(set(range(n + 1)) - set(js_q))[:10]
    for name, d, expect in (("/joint_command", jc, n), ("/state_estimate", est, n + 1),
                            ("/foot_wrenches", fw, n // 30 + 1)):
        assert len(d) >= 0.8 * expect, (name, len(d), expect)

    mismatches: list[str] = []

    def check(name: str, k: int, graph: dict[int, np.ndarray], loop: np.ndarray) -> None:
        if k in graph and not mismatches:
            err = np.abs(graph[k] - loop)
            if not np.all(err <= ATOL):
                g, lo = np.round(graph[k], 9).tolist(), np.round(loop, 9).tolist()
                mismatches.append(f"{name} differs first at tick {k}: max |graph - loop| = {err.max():.3g} "
                                  f"(graph {g}, loop {lo})")
                raise Mismatch(mismatches[0])

    exact = []
    ticks = []
    pressed: list[bool] = []

    def observe(k: int, sim, ctl) -> None:  # after the controller answered tick k, before the sim steps
        st = sim.state()
        check("/joint_states position", k, js_q, st.q)
        check("/joint_states velocity", k, js_dq, st.dq)
        exact.append(bool(np.array_equal(js_q[k], st.q)))
        e = ctl.estimate
        check("/state_estimate (p, v, omega)", k, est,
              np.concatenate([e.position, e.linear_velocity, e.angular_velocity]))
        check("/state_estimate foot_switch", k, switch,
              np.zeros(0) if e.foot_switch is None else e.foot_switch)
        pressed.append(k in switch and switch[k].size == 2 and bool(switch[k].any()))
        if k % ctl.n_period == 0:
            check("/foot_wrenches", k, fw, ctl.plan.wrenches.reshape(-1))
        check("/joint_command effort", k, jc, ctl.torque)
        ticks.append(k)

    try:
        metrics = run_scenario_loop(scen, overrides=overrides, observer=observe)
    except Mismatch:
        pass
    assert not mismatches, mismatches[0]
    assert ticks == list(range(n)), (ticks[:3], ticks[-3:], n)
    assert all(exact), "joint positions agree within 1e-9 but not bit for bit"
    assert any(pressed) is (overrides != NO_SWITCHES)  # the switches came through the graph (when on)
    assert metrics["fell"] is False and metrics["sync"] == "plain_loop"


def test_the_graph_s_late_reach_acts_on_the_stairs(graph_bag: tuple[dict, dict, Path, dict]) -> None:
    """The bit-for-bit agreement above is not vacuous for the contact switches: on random_stairs_short the
    graph's torques are those of the late reach, not of the same run without switches (which agrees with
    the graph until a foot is late, then not)."""
    from biped_bringup.loop_runner import run_scenario_loop
    from biped_bringup.scenario import load_scenario

    bag, _, scenario, overrides = graph_bag
    if scenario.stem != "random_stairs_short":
        pytest.skip("the stairs run only")
    jc = first_by_tick(bag["/joint_command"], lambda m: m.tick, lambda m: m.effort)
    differs: list[int] = []

    def observe(k: int, sim, ctl) -> None:
        if k in jc and not np.array_equal(jc[k], ctl.torque):
            differs.append(k)

    run_scenario_loop(load_scenario(scenario), overrides=NO_SWITCHES, observer=observe)
    assert differs and differs[0] >= 500, differs[:5]  # the first late landing, not the start


class Mismatch(Exception):
    """Stops the plain loop at the first tick that differs from the bag."""
