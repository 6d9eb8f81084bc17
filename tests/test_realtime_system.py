"""System test of `biped run --sync realtime`: the graph paced by the wall clock, as a user starts it.

The run is slowed to a real-time factor of 0.25 (`--rtf 0.25`: the sim steps 0.25 s of sim time per wall
second, the wall-time watchdogs stretched by 4) so that it is a functional test, not a timed one: whether
this machine keeps up at real time is `biped bench realtime`'s question (README). Checked: the CLI default
composes the controller in realtime (one controller_container process, no separate controller nodes), the
run completes without a fall, the sim stepped every tick and measured the age of every command it applied
(metrics.json's command_age_*, from its /diagnostics) and reported its pacing (late_ticks, slipped_ticks),
and the walk moved forward (ground truth).
Skipped ONLY when the executables are not installed. About 25 s of wall time.
"""

from __future__ import annotations

from pathlib import Path

from installed import ROOT, requires_install

pytestmark = requires_install()

SCENARIO = ROOT / "tests/scenarios/walk_1p5s.yaml"  # walk, 0.3 m/s from 0.3 s, 1.5 s


def test_realtime_run_composed_by_default(graph_run, tmp_path: Path) -> None:
    from biped_bringup.runner import COMPOSED_NODES, default_compose, realtime_overrides

    compose = default_compose(None, "realtime")  # what `biped run --sync realtime` without --compose runs
    assert compose == COMPOSED_NODES
    run = graph_run(SCENARIO, tmp_path / "run", sync="realtime", compose=compose,
                    overrides=realtime_overrides(0.25))
    assert run.code == 0, run.output
    logs = {p.stem for p in (tmp_path / "run" / "logs").glob("*.log")}
    assert "controller_container" in logs and not logs & {"estimator_node", "mpc_node", "lowlevel_node"}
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
