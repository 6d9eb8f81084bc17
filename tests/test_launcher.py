"""System tests of biped_bringup.launcher with real processes: no process is left behind after Ctrl-C
(SIGINT), also when a node ignores SIGINT/SIGTERM and has a child; a SIGKILLed node is named with its last log
lines, the others are stopped and the launcher exits non-zero; `biped run` interrupted by SIGTERM/SIGINT in
any phase (start-up included) leaves no node behind.

Processes are found by a unique marker in their command line (a scan of /proc, no psutil): the launcher's out
dir, which every node's command line holds (its --params-file of overrides, or an argument).
Needs the workspace environment (``make test`` sources scripts/env.sh).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest
from installed import requires_install

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "ros2_ws/install/biped_sim/lib/biped_sim/sim_node"

pytestmark = [requires_install(SIM), pytest.mark.usefixtures("ros_domain")]

# A launcher driven through the API: sim_node, a second sim_node "sim_b", and (with 'stubborn') a process that
# ignores SIGINT and SIGTERM and has a child in its group.
DRIVER = textwrap.dedent("""
    import sys
    from biped_bringup.launcher import Launcher, NodeSpec
    out, stubborn = sys.argv[1], sys.argv[2] == "stubborn"
    specs = [NodeSpec("biped_sim", "sim_node", overrides={"duration": 0.0}),
             NodeSpec("biped_sim", "sim_node", overrides={"duration": 0.0}, label="sim_b")]
    if stubborn:
        code = ("import signal, subprocess, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                "signal.signal(signal.SIGTERM, signal.SIG_IGN); "
                "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)', 'child', "
                "sys.argv[1]]); print('stubborn up', flush=True); "
                "time.sleep(120)")
        specs.append(NodeSpec("none", "stubborn", cmd=(sys.executable, "-c", code, out)))
    sys.exit(Launcher(specs, out_dir=out, grace=1.0).start().wait())
""")


def marked(marker: str) -> list[tuple[int, str]]:
    """(pid, cmdline) of every live (non-zombie) process whose command line contains ``marker``."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmd and state != "Z":
            out.append((int(d), cmd))
    return out


def wait_for(cond, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.1)
    return False


def logs_up(out: Path, names: list[str], text: str) -> bool:
    return all((out / f"{n}.log").exists() and text in (out / f"{n}.log").read_text() for n in names)


@pytest.fixture
def out(tmp_path):
    d = tmp_path / f"launch-{uuid.uuid4().hex[:12]}"
    yield d
    for pid, _ in marked(str(d)):  # never leave anything behind, even when a test fails
        os.kill(pid, signal.SIGKILL)


def env() -> dict[str, str]:
    return dict(os.environ)  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)


def test_cli_ctrl_c_leaves_no_process(out):
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "biped_bringup.launcher",
            "--out",
            str(out),
            "--grace",
            "3",
            "biped_sim/sim_node",
        ],
        env=env(),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert wait_for(lambda: logs_up(out, ["sim_node"], "sim_node: lockstep")), "sim_node did not start"
        assert marked(str(out))  # the node runs, found by the marker
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 130
    assert marked(str(out)) == []


def test_sigint_escalates_to_kill_and_takes_children(out):
    p = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(out), "stubborn"], env=env(), stderr=subprocess.PIPE, text=True
    )
    try:
        assert wait_for(
            lambda: (
                logs_up(out, ["sim_node", "sim_b"], "sim_node: lockstep")
                and logs_up(out, ["stubborn"], "stubborn up")
            )
        )
        assert any(" child " in c for _, c in marked(str(out)))  # the stubborn node's child
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=30)
        err = p.stderr.read()
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 130
    assert "stubborn" in err and "SIGKILL" in err  # it needed the last resort
    assert marked(str(out)) == []


def test_killed_node_is_named_rest_stopped_nonzero_exit(out):
    p = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(out), "plain"], env=env(), stderr=subprocess.PIPE, text=True
    )
    try:
        assert wait_for(lambda: logs_up(out, ["sim_node", "sim_b"], "sim_node: lockstep"))
        victims = [pid for pid, c in marked(str(out)) if "sim_b.overrides.yaml" in c]
        assert len(victims) == 1
        os.kill(victims[0], signal.SIGKILL)
        rc = p.wait(timeout=30)
        err = p.stderr.read()
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 1
    assert "sim_b" in err and "died unexpectedly" in err and "SIGKILL" in err
    assert "sim_node: lockstep" in err  # its last log lines are shown
    assert marked(str(out)) == []


# `biped run` interrupted in each phase: the recorder up (waiting for its discovery), the sim up (waiting for
# its topics), the whole graph stepping; with one process per node (so that each phase is a process of its
# own), and the default layout (controller_container, sim_container) once stepping. Every node it started
# must be gone when it exits (they run in their own sessions, so a runner killed by a plain SIGTERM used to
# leave the recorder and the sim as orphans).
STAND = ROOT / "src/biped_bringup/scenarios/stand.yaml"
WALK = ROOT / "src/biped_bringup/scenarios/walk_0p5.yaml"
PHASES = {  # phase -> reached(run out dir, the run's output so far)
    "recorder_started": lambda run, text: (run / "logs/recorder_node.log").exists(),
    "sim_started": lambda run, text: (run / "logs/sim_node.log").exists(),
    "graph_stepping": lambda run, text: (run / "logs/lowlevel_node.log").exists() and "sim t =" in text,
    "default_layout_stepping": lambda run, text: ((run / "logs/controller_container.log").exists()
                                                  and (run / "logs/sim_container.log").exists()
                                                  and "sim t =" in text),
}


@pytest.mark.parametrize(
    ("phase", "sig"),
    [(ph, signal.SIGTERM) for ph in PHASES] + [("sim_started", signal.SIGINT),
                                               ("default_layout_stepping", signal.SIGINT)],
    ids=[f"{ph}-SIGTERM" for ph in PHASES] + ["sim_started-SIGINT", "default_layout_stepping-SIGINT"],
)
def test_biped_run_interrupted_leaves_no_process(out, phase, sig):
    out.mkdir(parents=True)
    run, log_path = out / "r", out / "run.log"  # run: the marker, in every node's command line
    # the default layout runs at ~1.7x real time here: a 10 s walk, so that the signal comes before the end
    default = phase.startswith("default_layout")
    layout = [] if default else ["--compose", "none", "--no-record-in-sim"]
    scenario = WALK if default else STAND
    with open(log_path, "w") as log:
        p = subprocess.Popen(
            [sys.executable, "-m", "biped_bringup.cli", "run", str(scenario), "--out", str(run), "--no-plots",
             *layout],
            env=env(), stdout=log, stderr=subprocess.STDOUT, text=True,
        )
        try:
            reached = wait_for(lambda: PHASES[phase](run, log_path.read_text()), timeout=120)
            assert reached, f"phase {phase} not reached: {log_path.read_text()[-2000:]}"
            assert marked(str(run)), "no node found by the marker"
            p.send_signal(sig)
            rc = p.wait(timeout=60)
        finally:
            if p.poll() is None:
                p.kill()
    text = log_path.read_text()
    assert rc == 128 + sig, text[-2000:]
    assert "terminate called" not in text  # the client's spin thread was joined before exit
    assert marked(str(run)) == [], text[-2000:]
