"""report.py's reading of the sim's diagnostics from a bag."""

from __future__ import annotations

from types import SimpleNamespace as NS

from biped_bringup.report import SIM_STATUS, sim_status_metrics


def _diag(name: str, **values: object) -> NS:
    return NS(status=[NS(name=name, values=[NS(key=k, value=str(v)) for k, v in values.items()])])


def test_command_age_comes_from_the_last_sim_status() -> None:
    raw = {"/diagnostics": [
        (0.1, _diag(SIM_STATUS, command_age_p50_ticks=0, command_age_p99_ticks=9)),
        (0.2, _diag("lowlevel_node", command_age_p50_ticks=7)),
        (0.3, _diag(SIM_STATUS, command_age_p50_ticks=1, command_age_p99_ticks=3, command_age_max_ticks=12,
                    command_age_within_2_ticks=0.995, command_age_steps=3000, late_ticks=4,
                    slipped_ticks=17, real_time_factor=0.93)),
        (0.4, _diag("mpc_node")),
    ]}
    assert sim_status_metrics(raw) == {"command_age_p50_ticks": 1, "command_age_p99_ticks": 3,
                                        "command_age_max_ticks": 12, "command_age_within_2_ticks": 0.995,
                                        "command_age_steps": 3000, "late_ticks": 4, "slipped_ticks": 17,
                                        "sim_real_time_factor": 0.93}


def test_a_bag_without_them_gives_none() -> None:
    assert set(sim_status_metrics({}).values()) == {None}
    raw = {"/diagnostics": [(0.1, _diag(SIM_STATUS, tick=5))]}
    assert sim_status_metrics(raw)["command_age_p50_ticks"] is None
