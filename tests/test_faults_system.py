"""Node faults in a live lockstep run (issue 13, item 4): SIGKILL of each node, SIGSTOP of the MPC.

Each case is ``biped run`` (runner.run in this process, as the ``graph_run`` fixture does) of a 6 s
standing scenario (long enough for a progress line past KILL_AT on a fast machine); once the progress line
shows sim t >= KILL_AT the test signals one node's process group (its pid from logs/launcher.log). Asserts:
``biped run`` exits 1 and names the node and the cause in one line; metrics.json is written with the fault
(``run.fault``); the bag is readable and, unless the recorder itself was killed, closed cleanly (no open
segment) and covers the run up to the fault; no other node died of it (no Traceback in any log). The SIGSTOP
case also checks the low level's safe mode: with the MPC stopped, the low level damps from the MPC tick whose
plan did not come (within one MPC period of sim time).
About 10-15 s of wall time per case.
"""

from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import pytest
from installed import ROOT, requires_install

pytestmark = requires_install()
SCENARIO = ROOT / "tests/scenarios/stand_6s.yaml"
KILL_AT = 0.3  # s of sim time


def _pid(out: Path, node: str) -> int:
    text = (out / "logs/launcher.log").read_text()
    return int(re.findall(rf"started {node} \(pid (\d+)\)", text)[-1])


def _run(out: Path, node: str, sig: int, respawn: bool = False,
         overrides: dict | None = None) -> tuple[int, list[str], float]:
    """(exit code, printed lines, sim time of the signal) of one run with ``node`` signalled."""
    from biped_bringup.cli import RosRunClient
    from biped_bringup.runner import run

    lines: list[str] = []
    sent: list[float] = []

    def echo(line: str) -> None:
        lines.append(line)
        m = re.match(r"\s+sim t =\s+([\d.]+)", line)
        if m and not sent and float(m.group(1)) >= KILL_AT:
            os.killpg(_pid(out, node), sig)
            sent.append(float(m.group(1)))

    code = run(SCENARIO, out, RosRunClient(), echo=echo, plots=False, timeout_s=120.0, respawn=respawn,
               overrides=overrides)
    if sig == signal.SIGSTOP and sent:  # a stopped group left behind would outlive the test
        try:
            os.killpg(_pid(out, node), signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert sent, f"the run never reached sim t = {KILL_AT} s: {lines[-5:]}"
    return code, lines, sent[0]


def _no_traceback(out: Path, but: str) -> None:
    for log in (out / "logs").glob("*.log"):
        if log.stem != but:
            assert "Traceback" not in log.read_text(), log


@pytest.mark.parametrize("node", ["sim_node", "estimator_node", "mpc_node", "lowlevel_node", "recorder_node"])
def test_sigkill_names_node_and_keeps_bag(tmp_path: Path, ros_domain: str, node: str) -> None:
    import json

    from biped_bringup.bagio import bag_info, read_bag

    out = tmp_path / "r"
    # segments roll on sim time (2 s by default): for the recorder's own kill at 0.3 s, 0.1 s segments, so
    # that closed segments exist before it (what a killed recorder leaves: its closed segments, not the open)
    seg = {"recorder_node": {"segment_seconds": 0.1}} if node == "recorder_node" else None
    code, lines, t_kill = _run(out, node, signal.SIGKILL, overrides=seg)
    text = "\n".join(lines)
    assert code == 1, text
    assert f"run: node {node} killed by SIGKILL at sim t = " in text, text
    m = json.loads((out / "metrics.json").read_text())
    assert m["run"]["fault"]["node"] == node and m["run"]["fault"]["cause"] == "killed by SIGKILL", m["run"]
    assert m["run"]["exit_code"] == 1
    info = bag_info(out / "bag")
    if node == "recorder_node":  # closed segments only: the note says so, the report uses them
        assert not m["run"]["bag_complete"] and "lost" in m["run"]["note"], m["run"]
        assert 0.0 < m["sim_time_s"] <= t_kill + 0.1, (m["sim_time_s"], t_kill)  # what the segments hold
    else:
        assert info.unclosed == () and m["run"]["bag_complete"], (info.unclosed, m["run"])
        # the bag goes up to the fault: at least to the sim time the signal was sent at
        # (t_kill is the progress line's sim time: the client's, from the sim's 10 Hz /diagnostics)
        assert m["run"]["recorded_sim_time_s"] == round(m["sim_time_s"], 3), m["run"]
        assert m["sim_time_s"] >= t_kill - 0.0051, (m["sim_time_s"], t_kill)
    bag = read_bag(out / "bag", topics=["/joint_states"])
    assert len(bag["/joint_states"]) >= 1
    assert "sim_time_s" in m and m["fell"] is False, m
    _no_traceback(out, node)


def test_sigstop_of_mpc_is_named_and_the_low_level_damps(tmp_path: Path, ros_domain: str) -> None:
    import json

    from biped_bringup.bagio import bag_info, read_bag

    out = tmp_path / "r"
    code, lines, t_stop = _run(out, "mpc_node", signal.SIGSTOP)
    text = "\n".join(lines)
    assert code == 1, text
    assert "run: node mpc_node stopped (SIGSTOP) for " in text, text
    m = json.loads((out / "metrics.json").read_text())
    assert m["run"]["fault"]["node"] == "mpc_node" and m["run"]["bag_complete"], m["run"]
    assert bag_info(out / "bag").unclosed == ()
    bag = read_bag(out / "bag", topics=["/joint_command", "/foot_wrenches"])
    last_plan = max(int(w.tick) for _, w in bag["/foot_wrenches"])
    cmds = {int(c.tick): int(c.mode) for _, c in bag["/joint_command"]}
    # the next MPC tick's plan never came: from that tick on the low level damps (MODE_SAFE_DAMPING)
    assert cmds.get(last_plan + 30) == 1, (last_plan, sorted(cmds)[-3:])
    assert all(mode == 0 for k, mode in cmds.items() if 0 < k < last_plan + 30)
    assert all(mode == 1 for k, mode in cmds.items() if k >= last_plan + 30)
    _no_traceback(out, "mpc_node")


def test_respawn_restarts_a_killed_mpc(tmp_path: Path, ros_domain: str) -> None:
    import json

    out = tmp_path / "r"
    code, lines, _ = _run(out, "mpc_node", signal.SIGKILL, respawn=True)
    text = "\n".join(lines)
    assert "run: node mpc_node killed by SIGKILL at sim t = " in text and "respawning it (1 of" in text, text
    m = json.loads((out / "metrics.json").read_text())
    assert code == 0, text  # the run went on to its end
    assert m["run"]["respawns"] == {"mpc_node": 1} and m["run"]["fault"] is None, m["run"]
    assert m["sim_time_s"] >= 5.9, m["sim_time_s"]  # recorded to the end (stand_6s: 6 s)
    assert isinstance(m["fell"], bool)  # recovered or reported fallen
    assert (out / "logs/mpc_node.log").read_text().count("# ") >= 2  # both starts in the one log
