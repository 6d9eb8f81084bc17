"""System test of `biped run --sync realtime`: the graph paced by the wall clock, as a user starts it.

The run is slowed to a real-time factor of 0.25 (`--rtf 0.25`: the sim steps 0.25 s of sim time per wall
second, the wall-time watchdogs stretched by 4) so that it is a functional test, not a timed one: whether
this machine keeps up at real time is `biped bench realtime`'s question (README). Checked: the CLI default
composes the controller in realtime (one controller_container process, no separate controller nodes), the
run completes without a fall (by default with the recorder inside the sim's process, sim_container; once
with a separate recorder), the sim stepped every tick and measured the age of every command it applied
(metrics.json's command_age_*, from its /diagnostics) and reported its pacing (late_ticks, slipped_ticks),
and the walk moved forward (ground truth).
Skipped ONLY when the executables are not installed. About 30 s of wall time.
"""

from __future__ import annotations

from pathlib import Path

from installed import ROOT, requires_install

pytestmark = requires_install()

SCENARIO = ROOT / "tests/scenarios/walk_1p5s.yaml"  # walk, 0.3 m/s from 0.3 s, 1.5 s


def test_realtime_run_composed_by_default(graph_run, tmp_path: Path) -> None:
    from biped_bringup.bagio import read_bag
    from biped_bringup.runner import (
        COMPOSED_NODES,
        default_compose,
        default_record_in_sim,
        realtime_overrides,
    )

    # what `biped run --sync realtime` without --compose or --[no-]record-in-sim runs
    compose, record_in_sim = default_compose(None), default_record_in_sim(None)
    assert compose == COMPOSED_NODES and record_in_sim
    run = graph_run(SCENARIO, tmp_path / "run", sync="realtime", compose=compose,
                    overrides=realtime_overrides(0.25), record_in_sim=record_in_sim)
    assert run.code == 0, run.output
    logs = {p.stem for p in (tmp_path / "run" / "logs").glob("*.log")}
    assert {"sim_container", "controller_container"} <= logs
    assert not logs & {"estimator_node", "mpc_node", "lowlevel_node", "sim_node", "recorder_node"}
    # the sim takes its /joint_command itself at each step while the recorder's own subscription of it is
    # polled with its others (biped_ros.spin's keys per node): both get the commands
    bag = read_bag(tmp_path / "run" / "bag", topics=["/joint_states", "/joint_command"])
    ticks = {m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000 for _, m in bag["/joint_states"]}
    assert ticks == set(range(1501))  # every state the sim published, recorded in the same process
    # the commands the container answered (most ticks in realtime; none if the sim's self-taken
    # /joint_command also hid the recorder's subscription of it)
    assert len(bag["/joint_command"]) > 750
    m = run.metrics
    assert m["sync"] == "realtime"
    assert not m["fell"]
    assert m["command_age_steps"] == 1500  # every tick stepped, each with the age of its command
    assert 0 <= m["command_age_p50_ticks"] <= m["command_age_p99_ticks"] <= m["command_age_max_ticks"]
    assert 0.0 < m["command_age_within_2_ticks"] <= 1.0
    assert 0.1 < m["real_time_factor"] <= 0.3  # paced at 0.25 (sim s per wall s), start-up included
    assert 0.1 < m["sim_real_time_factor"] <= 0.26  # the sim's own pace, from its first step
    # the default pacing never steps a backlog (max_catch_up_ticks 1): a late tick is given up and counted
    assert m["late_ticks"] == 0 and m["slipped_ticks"] >= 0
    assert m["distance_x_m"] > 0.1  # ground truth: it walked (0.3 m/s over 1.2 s in lockstep: 0.25 m)


def test_realtime_run_with_a_separate_recorder(graph_run, tmp_path: Path) -> None:
    """`biped run --sync realtime --no-record-in-sim`: the recorder in its own process."""
    from biped_bringup.bagio import read_bag
    from biped_bringup.runner import default_compose, realtime_overrides

    run = graph_run(SCENARIO, tmp_path / "run", sync="realtime", compose=default_compose(None),
                    overrides=realtime_overrides(0.25), record_in_sim=False)
    assert run.code == 0, run.output
    logs = {p.stem for p in (tmp_path / "run" / "logs").glob("*.log")}
    assert {"sim_node", "recorder_node", "controller_container"} <= logs and "sim_container" not in logs
    metrics = run.metrics
    assert not metrics["fell"] and metrics["command_age_steps"] == 1500 and metrics["distance_x_m"] > 0.1
    bag = read_bag(tmp_path / "run" / "bag", topics=["/joint_states"])
    ticks = {m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000 for _, m in bag["/joint_states"]}
    assert ticks == set(range(1501))
