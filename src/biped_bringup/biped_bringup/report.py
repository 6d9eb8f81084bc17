"""`biped report`: metrics.json and plots of a run from its bag alone, and the summary table. No rclpy.

:func:`report` reads the bag (``bagio``), the scenario the runner stored in its metadata (custom_data
``biped.scenario``: the scenario YAML, ``biped.sync``; ``recorder.wall_time_s``), extracts the arrays
(``bagdata``), computes the metrics (``metrics.compute_metrics``), writes ``DIR/metrics.json`` and draws
``DIR/plots/*.png`` (``plots``). ``biped run`` calls the same function once its run has ended.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from biped_bringup.bagdata import bag_data
from biped_bringup.bagio import bag_info, read_bag
from biped_bringup.metrics import compute_metrics
from biped_bringup.scenario import scenario_from_dict

HEADER_KEYS = ("scenario", "model", "gait", "sync", "estimator")
SIM_STATUS = "sim_node: simulator"  # the DiagnosticStatus name sim_node publishes
# sim status key -> (metrics.json key, type): the sim's measure of the applied command's age
# (biped_sim.command_age) and of its pacing: its own real-time factor (sim s per wall s from its first step),
# realtime ticks stepped in a burst or given up (biped_sim.pacing)
SIM_STATUS_METRICS = {key: (key, kind) for key, kind in (
    ("command_age_p50_ticks", int), ("command_age_p99_ticks", int), ("command_age_max_ticks", int),
    ("command_age_within_2_ticks", float), ("command_age_steps", int), ("late_ticks", int),
    ("slipped_ticks", int))} | {"real_time_factor": ("sim_real_time_factor", float)}


def last_sim_status(raw: dict[str, list[tuple[float, Any]]]) -> dict[str, str]:
    """The key/values of the last sim_node status on /diagnostics in a bag ({} if there is none)."""
    for _t, arr in reversed(raw.get("/diagnostics", [])):
        for st in arr.status:
            if st.name == SIM_STATUS:
                return {kv.key: kv.value for kv in st.values}
    return {}


def sim_status_metrics(raw: dict[str, list[tuple[float, Any]]]) -> dict[str, Any]:
    """SIM_STATUS_METRICS from the sim's last diagnostics (None for a key the bag does not have)."""
    status = last_sim_status(raw)
    out: dict[str, Any] = {}
    for key, (name, kind) in SIM_STATUS_METRICS.items():
        try:
            out[name] = kind(status[key])
        except (KeyError, ValueError):
            out[name] = None
    return out


def report(bag_dir: str | Path, out_dir: str | Path, plots: bool = True) -> dict[str, Any]:
    """Compute ``out_dir/metrics.json`` and ``out_dir/plots/*.png`` from a bag alone; returns the metrics."""
    bag_dir, out_dir = Path(bag_dir), Path(out_dir)
    info = bag_info(bag_dir)
    cd = info.custom_data
    scenario = None
    if "biped.scenario" in cd:
        scenario = scenario_from_dict(yaml.safe_load(cd["biped.scenario"]))
    raw = read_bag(bag_dir)
    d = bag_data(raw, scenario)
    m = compute_metrics(d.series())
    st = raw.get("/state_estimate", [])
    est_source = st[0][1].source if st else None
    header = {
        "scenario": scenario.name if scenario else cd.get("biped.scenario_name", bag_dir.name),
        "model": scenario.model if scenario else None,
        "gait": scenario.gait if scenario else None,
        "sync": cd.get("biped.sync"),
        "estimator": est_source or (scenario.estimator if scenario else None),
    }
    wall = float(cd["recorder.wall_time_s"]) if "recorder.wall_time_s" in cd else None
    sim_span = float(d.t[-1] - d.t[0])
    extra = {
        "wall_time_s": wall,
        "real_time_factor": (sim_span / wall) if wall else None,
        "contact_source": d.contact_source,
        **sim_status_metrics(raw),
        "events": [e.get("event") for e in d.events],
        "bag": str(bag_dir),
    }
    out = {**header, **m, **extra}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(out, indent=2) + "\n")
    if plots:
        from biped_bringup.plots import write_plots

        write_plots(d, out_dir / "plots", title=str(header["scenario"]))
    return out


def summary_table(m: dict[str, Any]) -> str:
    """A two-column text table of the main metrics."""
    rows = [
        ("scenario", m.get("scenario")), ("model / gait", f"{m.get('model')} / {m.get('gait')}"),
        ("sync / estimator", f"{m.get('sync')} / {m.get('estimator')}"),
        ("sim time [s]", m.get("sim_time_s")), ("wall time [s]", m.get("wall_time_s")),
        ("real-time factor: run / sim's own pace",
         (m.get("real_time_factor"), m.get("sim_real_time_factor"))),
        ("command age p50 / p99 [ticks], within 2", (m.get("command_age_p50_ticks"),
                                                     m.get("command_age_p99_ticks"),
                                                     m.get("command_age_within_2_ticks"))),
        ("fell (t [s])", f"{m.get('fell')} ({m.get('fall_time_s')})"),
        ("vx error rms / max [m/s]", (m.get("vx_error_rms_mps"), m.get("vx_error_max_mps"))),
        ("vy error rms / max [m/s]", (m.get("vy_error_rms_mps"), m.get("vy_error_max_mps"))),
        ("yaw rate error rms [rad/s]", m.get("yaw_rate_error_rms_radps")),
        ("distance x [m]", m.get("distance_x_m")),
        ("height mean / min [m]", (m.get("height_mean_m"), m.get("height_min_m"))),
        ("roll / pitch max [deg]", (m.get("roll_max_abs_deg"), m.get("pitch_max_abs_deg"))),
        ("roll / pitch mean, 2nd half [deg]", (m.get("roll_mean_deg"), m.get("pitch_mean_deg"))),
        ("max torque [N m] (violations)",
         f"{_f(m.get('max_abs_torque_nm'))} ({m.get('torque_limit_violations')})"),
        ("max joint speed [rad/s] (viol.)",
         f"{_f(m.get('max_abs_joint_speed_radps'))} ({m.get('joint_speed_limit_violations')})"),
        ("MPC solve p50/p99/max [ms]",
         tuple((m.get("mpc_solve_ms") or {}).get(k) for k in ("p50", "p99", "max"))),
        ("MPC updates / failures", f"{m.get('mpc_updates')} / {m.get('mpc_failures')}"),
        ("estimator vel rms err [m/s]", m.get("estimator_velocity_rms_error_mps")),
        ("flight time fraction", m.get("flight_time_fraction")),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {_f(v)}" for k, v in rows)


def _f(v: Any) -> str:
    if isinstance(v, tuple):
        return " / ".join(_f(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)

