"""Start node executables from the install space as separate OS processes and supervise them.

No rclpy (a plain process supervisor: ros2 launch is not available from the PyPI wheels).

Each node runs as ``<prefix>/lib/<package>/<executable> --ros-args --params-file <yaml> [--params-file
<out>/<node>.overrides.yaml]`` (exactly what ``ros2 run`` starts), in its own session / process group, with
the launcher's environment (so its ROS_DOMAIN_ID), its output (stdout and stderr) in ``<out>/<node>.log``.

Supervision (``Launcher.wait``):
- Ctrl-C / SIGTERM to the launcher: every node gets SIGINT; after ``grace`` s the remaining groups get
  SIGTERM, after ``grace`` s more SIGKILL. Exit code 130 (SIGINT) or 143 (SIGTERM).
- a node exits on its own: if its spec says ``on_exit="stop"`` and its code is 0 (e.g. sim_node at its
  ``duration``), the others are stopped and the launch ends with 0; otherwise the launcher names it, prints
  the last lines of its log, stops the rest and ends with 1.
- whole process groups are signalled, so the ros-wheels bootstrapper's re-exec (an ``execve``, same pid) and
  any child a node starts go too; ``stop()`` returns only when no process of any group is left. A stopped
  (SIGSTOP) group gets SIGCONT after the SIGINT, so that it can act on it (close its bag, say).
- for a supervisor of its own (``runner.GraphSession``): ``poll_exited()`` (the next node that exited),
  ``stopped(min_s)`` (nodes whose process has been stopped, state T in /proc, for ``min_s`` s or more) and
  ``restart(name)`` (start one exited node again, as launch's ``respawn=True`` does).

API::

    specs = [NodeSpec("biped_sim", "sim_node", params_file="src/biped_bringup/config/sim_node.yaml",
                      overrides={"duration": 5.0}, on_exit="stop")]
    with Launcher(specs, out_dir="out/run") as launch:
        code = launch.wait()            # or wait(until=lambda: ..., timeout=10.0)
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

DEFAULT_GRACE = 5.0  # s between SIGINT and SIGTERM, and between SIGTERM and SIGKILL
POLL = 0.05  # s
TAIL_LINES = 20


class LaunchError(RuntimeError):
    """An executable or parameter file is missing, or a node could not be started."""


@dataclass(frozen=True)
class NodeSpec:
    """One node process.

    package/executable: found as ``<prefix>/lib/<package>/<executable>`` in AMENT_PREFIX_PATH
    (or the launcher's ``prefixes``);
    node_name: the ROS node name the overrides file is written for (default: the executable);
    params_files: params files in load order (e.g. config/shared.yaml, then config/<node>.yaml, from
    biped_bringup.config_files.params_files); params_file: one more after them, or None; overrides:
    parameters that win over all of them;
    on_exit: "fail" (any exit while the launch runs is a failure) or "stop" (exit 0 ends the launch with 0);
    cmd: an explicit argv instead of the install-space executable (tests, non-ROS helpers);
    env: variables added to the launcher's environment;
    composed: the nodes this process runs (a container, e.g. biped_mpc's controller_container;
    :func:`compose`): their names are its arguments, their params files its params files (each once, in
    order) and their overrides one block per node in its overrides file.
    """

    package: str
    executable: str
    params_file: str | None = None
    params_files: tuple[str, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict)
    node_name: str | None = None
    on_exit: str = "fail"
    cmd: tuple[str, ...] | None = None
    env: dict[str, str] = field(default_factory=dict)
    label: str | None = None
    composed: tuple[NodeSpec, ...] = ()

    def __post_init__(self) -> None:
        if self.on_exit not in ("fail", "stop"):
            raise ValueError(f"NodeSpec.on_exit = {self.on_exit!r}: allowed values 'fail', 'stop'")
        if self.composed and (self.overrides or self.params_file or self.params_files):
            raise ValueError(f"NodeSpec {self.name}: a container's parameters are those of its composed "
                             "nodes")

    @property
    def name(self) -> str:
        return self.label or self.node_name or self.executable


def compose(specs: Sequence[NodeSpec], names: Sequence[str], package: str, executable: str,
            label: str) -> list[NodeSpec]:
    """`specs` with the nodes named `names` (node names) replaced by one container process running them
    (NodeSpec.composed), where the first of them was; its on_exit is "stop" if any of theirs is."""
    chosen = [s for s in specs if (s.node_name or s.executable) in names]
    if len(set(names)) != len(names) or len(chosen) != len(names):
        raise ValueError(f"compose: {list(names)} must name different nodes, each once among the specs "
                         f"{[s.node_name or s.executable for s in specs]}")
    if any(s.node_name not in (None, s.executable) for s in chosen):
        raise ValueError("compose: a renamed node cannot be composed (the container names its nodes)")
    if any(s.cmd is not None for s in chosen):
        raise ValueError("compose: a node with an explicit cmd cannot be composed")
    on_exit = "stop" if any(s.on_exit == "stop" for s in chosen) else "fail"
    container = NodeSpec(package, executable, label=label, on_exit=on_exit, composed=tuple(chosen))
    out: list[NodeSpec] = []
    for s in specs:
        if s is chosen[0]:
            out.append(container)
        elif s not in chosen:
            out.append(s)
    return out


@dataclass
class Running:
    spec: NodeSpec
    proc: subprocess.Popen[bytes]
    log_path: Path
    pgid: int
    returncode: int | None = None
    stopped_since: float | None = None  # time.monotonic() the process was first seen stopped (SIGSTOP)
    starts: int = 1  # 1 + the number of restarts


def process_stopped(pid: int) -> bool:
    """True if process ``pid`` is stopped by a signal (SIGSTOP/SIGTSTP: state T in /proc/<pid>/stat; a
    traced stop, t, too)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            state = f.read().rsplit(b")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state in (b"T", b"t")


def find_executable(package: str, executable: str, prefixes: Sequence[str] | None = None) -> Path:
    """``<prefix>/lib/<package>/<executable>`` of the first prefix that has it (AMENT_PREFIX_PATH order)."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in prefixes:
        p = Path(prefix) / "lib" / package / executable
        if p.is_file() and os.access(p, os.X_OK):
            return p
    raise LaunchError(
        f"no executable {package}/{executable} under lib/ of {list(prefixes)}: build the workspace "
        "('make setup') and source scripts/env.sh"
    )


def tail(path: Path, n: int = TAIL_LINES) -> list[str]:
    """The last ``n`` lines of a log file ([] if it does not exist)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 64 * 1024))
            return f.read().decode(errors="replace").splitlines()[-n:]
    except OSError:
        return []


def group_alive(pgid: int) -> bool:
    """True if any process of process group ``pgid`` still exists (zombies awaiting their parent count)."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def describe_exit(code: int | None) -> str:
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def parameter_files(spec: NodeSpec, out_dir: Path) -> list[str]:
    """The --params-file list of one process: each of its nodes' params files in load order (each file
    once, absolute), then, if any node has overrides, ``<out_dir>/<spec.name>.overrides.yaml`` (written
    here: one block per node name, so a container's nodes each get theirs). LaunchError on a missing file."""
    files: list[str] = []
    nodes = spec.composed or (spec,)
    for c in nodes:
        for params_file in (*c.params_files, *([c.params_file] if c.params_file else [])):
            if not Path(params_file).is_file():
                raise LaunchError(f"{c.name}: parameter file {params_file} does not exist")
            if str(Path(params_file).resolve()) not in files:
                files.append(str(Path(params_file).resolve()))
    blocks = {f"/{c.node_name or c.executable}": {"ros__parameters": dict(c.overrides)}
              for c in nodes if c.overrides}
    if blocks:
        p = out_dir / f"{spec.name}.overrides.yaml"
        p.write_text(yaml.safe_dump(blocks))
        files.append(str(p.resolve()))
    return files


class Launcher:
    """Starts ``specs`` in order, supervises them, stops them all (see the module docstring)."""

    def __init__(
        self,
        specs: Sequence[NodeSpec],
        out_dir: str | os.PathLike[str] = "out/launch",
        grace: float = DEFAULT_GRACE,
        prefixes: Sequence[str] | None = None,
        echo: Callable[[str], None] | None = None,
    ) -> None:
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f"node names must be unique, got {names}")
        self.specs = list(specs)
        self.out_dir = Path(out_dir)
        self.grace = grace
        self.prefixes = prefixes
        self.running: list[Running] = []
        self.failed: str | None = None  # name of the node whose exit failed the launch
        self.failure_lines: list[str] = []
        self._signal: int | None = None
        self.echo = echo or (lambda s: print(s, file=sys.stderr, flush=True))

    # ------------------------------------------------------------------ start
    def argv(self, spec: NodeSpec) -> list[str]:
        """The command line of one node (overrides are written to ``<out>/<node>.overrides.yaml``)."""
        if spec.cmd is not None:
            return list(spec.cmd)
        argv = [str(find_executable(spec.package, spec.executable, self.prefixes))]
        argv += [c.executable for c in spec.composed]  # the container creates the node class of that name
        files = parameter_files(spec, self.out_dir)
        if files:
            argv.append("--ros-args")
            for f in files:
                argv += ["--params-file", f]
        return argv

    def start(self) -> Launcher:
        """Start every node (on a failure to start, stop those already started and raise LaunchError)."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            for spec in self.specs:
                self.running.append(self._spawn(spec))
        except (OSError, LaunchError) as e:
            self.stop()
            raise LaunchError(str(e)) from e
        return self

    def _spawn(self, spec: NodeSpec, mode: str = "wb") -> Running:
        argv = self.argv(spec)
        log_path = self.out_dir / f"{spec.name}.log"
        env = {**os.environ, **{k: v for c in spec.composed for k, v in c.env.items()}, **spec.env}
        with open(log_path, mode) as log:
            log.write(f"# {' '.join(argv)}\n".encode())
            log.flush()
            proc = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                start_new_session=True,  # own session and process group: Ctrl-C of the terminal
            )  # reaches only the launcher, which forwards it
        self.echo(f"launcher: started {spec.name} (pid {proc.pid}), log {log_path}")
        return Running(spec, proc, log_path, pgid=proc.pid)

    def restart(self, name: str) -> Running:
        """Start the exited node ``name`` again (its log continues; what is left of its old process group is
        killed first). Raises ValueError if it is still running, LaunchError if it cannot start."""
        i, old = next((i, r) for i, r in enumerate(self.running) if r.spec.name == name)
        if old.returncode is None and old.proc.poll() is None:
            raise ValueError(f"restart({name!r}): still running")
        if group_alive(old.pgid):
            self._signal_groups([old], signal.SIGKILL)
        new = self._spawn(old.spec, mode="ab")
        new.starts = old.starts + 1
        self.running[i] = new
        return new

    def poll_exited(self) -> Running | None:
        """The next node that exited since the last call (its ``returncode`` set), or None."""
        return self._poll()

    def stopped(self, min_s: float, now: float | None = None) -> list[Running]:
        """Running nodes whose process has been stopped (SIGSTOP) for at least ``min_s`` s (as seen by the
        calls of this method: call it every poll)."""
        now = time.monotonic() if now is None else now
        out = []
        for r in self.running:
            if r.returncode is not None or not process_stopped(r.proc.pid):
                r.stopped_since = None
                continue
            if r.stopped_since is None:
                r.stopped_since = now
            if now - r.stopped_since >= min_s:
                out.append(r)
        return out

    # ------------------------------------------------------------------ supervise
    def _on_signal(self, signum: int, _frame: Any) -> None:
        self._signal = signum

    def wait(self, until: Callable[[], bool] | None = None, timeout: float | None = None) -> int:
        """Supervise until ``until()`` is true (0), ``timeout`` s passed (0), a node with on_exit="stop"
        exited 0 (0), a node failed (1), or SIGINT/SIGTERM arrived (130/143). All nodes are stopped
        before returning.

        Installs SIGINT/SIGTERM handlers while waiting when called from the main thread.
        """
        old: dict[signal.Signals, Any] = {}
        import threading

        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                old[s] = signal.signal(s, self._on_signal)
        t_end = None if timeout is None else time.monotonic() + timeout
        code = 0
        try:
            while True:
                if self._signal is not None:
                    self.echo(f"launcher: {signal.Signals(self._signal).name}, stopping all nodes")
                    code = 128 + self._signal
                    break
                exited = self._poll()
                if exited is not None:
                    r = exited
                    if r.spec.on_exit == "stop" and r.returncode == 0:
                        self.echo(f"launcher: {r.spec.name} finished (exit code 0), stopping the others")
                        code = 0
                    else:
                        self.failed = r.spec.name
                        self.failure_lines = tail(r.log_path)
                        self.echo(
                            f"launcher: {r.spec.name} (pid {r.proc.pid}) died unexpectedly: "
                            f"{describe_exit(r.returncode)}; last lines of {r.log_path}:\n"
                            + "\n".join("    " + ln for ln in self.failure_lines)
                        )
                        code = 1
                    break
                if until is not None and until():
                    break
                if t_end is not None and time.monotonic() >= t_end:
                    break
                time.sleep(POLL)
        finally:
            self.stop()
            for s, h in old.items():
                signal.signal(s, h)
        return code

    def _poll(self) -> Running | None:
        for r in self.running:
            if r.returncode is None:
                rc = r.proc.poll()
                if rc is not None:
                    r.returncode = rc
                    return r
        return None

    # ------------------------------------------------------------------ stop
    def _alive(self) -> list[Running]:
        out = []
        for r in self.running:
            if r.returncode is None:
                r.returncode = r.proc.poll()
            if r.returncode is None or group_alive(r.pgid):
                out.append(r)
        return out

    def _signal_groups(self, rs: Sequence[Running], sig: int) -> None:
        for r in rs:
            try:
                os.killpg(r.pgid, sig)
            except ProcessLookupError:
                pass

    def _wait_gone(self, seconds: float) -> list[Running]:
        end = time.monotonic() + seconds
        alive = self._alive()
        while alive and time.monotonic() < end:
            time.sleep(POLL)
            alive = self._alive()
        return alive

    def stop(self) -> None:
        """SIGINT every process group, then SIGTERM after ``grace`` s, then SIGKILL; returns when none
        is left. Idempotent."""
        alive = self._alive()
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not alive:
                break
            if sig != signal.SIGINT:
                self.echo(
                    f"launcher: {[r.spec.name for r in alive]} still running: {signal.Signals(sig).name}"
                )
            self._signal_groups(alive, sig)
            if sig != signal.SIGKILL:  # a stopped (SIGSTOP) process acts on the signal only once continued
                self._signal_groups(alive, signal.SIGCONT)
            alive = self._wait_gone(self.grace if sig != signal.SIGKILL else 10.0)
        for r in self.running:
            if r.returncode is None:
                r.returncode = r.proc.wait(timeout=1.0)

    def __enter__(self) -> Launcher:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


# ---------------------------------------------------------------------- command line
def _parse_value(text: str) -> Any:
    return yaml.safe_load(text) if text != "" else ""


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="biped launch",
        description="Start ROS 2 node executables from the install space as supervised processes, each with "
        "<config-dir>/shared.yaml and <config-dir>/<executable>.yaml as --params-file (those that exist). "
        "Ctrl-C stops all.",
    )
    ap.add_argument("nodes", nargs="+", metavar="PKG/EXE", help="e.g. biped_sim/sim_node biped_mpc/mpc_node")
    ap.add_argument("--out", default="out/launch", help="folder of the per-node logs (default out/launch)")
    ap.add_argument(
        "--config-dir",
        help="folder of shared.yaml and <executable>.yaml params files (default: biped_bringup's config/)",
    )
    ap.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="EXE:NAME=VALUE",
        help="parameter override (YAML value), e.g. -p sim_node:duration=5.0",
    )
    ap.add_argument(
        "--stop-on-exit",
        action="append",
        default=None,
        metavar="EXE",
        help="a node whose exit 0 ends the launch successfully (default: sim_node)",
    )
    ap.add_argument("--timeout", type=float, default=None, help="s wall, then stop all and exit 0")
    ap.add_argument(
        "--grace", type=float, default=DEFAULT_GRACE, help="s between SIGINT, SIGTERM and SIGKILL"
    )
    return ap


def specs_from_args(a: argparse.Namespace) -> list[NodeSpec]:
    from biped_bringup.config_files import config_dir, params_files

    cfg = Path(a.config_dir) if a.config_dir else config_dir()
    overrides: dict[str, dict[str, Any]] = {}
    for p in a.param:
        try:
            target, kv = p.split(":", 1)
            key, val = kv.split("=", 1)
        except ValueError:
            raise ValueError(f"-p {p!r}: expected EXE:NAME=VALUE, e.g. sim_node:duration=5.0") from None
        overrides.setdefault(target, {})[key] = _parse_value(val)
    stop_on = set(a.stop_on_exit or ["sim_node"])
    specs = []
    for n in a.nodes:
        try:
            pkg, exe = n.split("/", 1)
        except ValueError:
            raise ValueError(f"node {n!r}: expected PKG/EXE, e.g. biped_sim/sim_node") from None
        specs.append(
            NodeSpec(
                package=pkg,
                executable=exe,
                params_files=tuple(str(p) for p in params_files(exe, cfg)),
                overrides=overrides.pop(exe, {}),
                on_exit="stop" if exe in stop_on else "fail",
            )
        )
    if overrides:
        raise ValueError(f"-p for node(s) not launched: {sorted(overrides)}")
    return specs


def launch_main(argv: Sequence[str] | None = None) -> int:
    """``biped launch`` / ``python -m biped_bringup.launcher``: returns the exit code."""
    a = build_parser().parse_args(argv)
    try:
        specs = specs_from_args(a)
        launcher = Launcher(specs, out_dir=a.out, grace=a.grace)
    except (ValueError, LaunchError) as e:
        print(f"launcher: {e}", file=sys.stderr)
        return 2
    # a SIGINT/SIGTERM while the nodes start is noted, not fatal: wait() sees it at once and stops them all
    # (the default SIGTERM action would end this process and leave the nodes, in their own sessions, behind)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, launcher._on_signal)
    try:
        launcher.start()
        code = launcher.wait(timeout=a.timeout)
    except LaunchError as e:
        print(f"launcher: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C before wait() took over the signal
        code = 130
    finally:
        launcher.stop()
    print(f"launcher: all nodes stopped (exit code {code})", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(launch_main())
