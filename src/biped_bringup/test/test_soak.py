"""biped_bringup.soak: the memory summary of a soak run (pure) and the RSS reader."""

from __future__ import annotations

import os

from biped_bringup.soak import group_rss_kb, summarize


def test_growth_from_the_first_sample_after_warmup_to_the_last() -> None:
    samples = [(10.0, {"sim_node": 1000, "mpc_node": 500}), (70.0, {"sim_node": 2000, "mpc_node": 500}),
               (130.0, {"sim_node": 2100, "mpc_node": 0}), (190.0, {"sim_node": 2200})]
    s = summarize(samples, warmup_s=60.0)
    assert s["sim_node"] == {"rss_start_kb": 2000, "rss_end_kb": 2200, "growth_pct": 10.0}
    assert s["mpc_node"] == {"rss_start_kb": 500, "rss_end_kb": 500, "growth_pct": 0.0}  # 0 = gone


def test_short_runs_use_the_first_sample() -> None:
    assert summarize([(5.0, {"x": 100}), (9.0, {"x": 103})], warmup_s=60.0)["x"]["growth_pct"] == 3.0


def test_group_rss_of_this_process_group() -> None:
    assert group_rss_kb(os.getpgid(0)) > 1000  # this Python alone is some MB
    assert group_rss_kb(2**22 + 12345) == 0
