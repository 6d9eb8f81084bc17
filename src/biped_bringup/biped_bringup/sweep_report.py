"""A sweep's summary.md and plots from its rows (biped_bringup.sweep's runs.jsonl). Pure: no Ray, no rclpy.

summary.md: the sweep (scenario, runs, wall time, CPUs), the pass rate per variant (the settings of a row
without its seed: each --grid point) with a 95 % Wilson interval, the pass rate per speed (speed_mps), a
pass map over push magnitude x direction when the rows have pushes, the landing labels when the rows have
them (--touchdowns), and a table of every run that did not pass.
plots/pass_rate_per_speed.png: pass rate against speed, one line per variant (its speed setting aside).
plots/push_failure_map.png: when the pushes vary, each (direction, magnitude) on a polar plot, coloured by
its pass rate over seeds.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

Row = Mapping[str, Any]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a pass rate k/n, as (low, high) fractions; (0, 1) for n = 0."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def variant_label(row: Row, without: Sequence[str] = ()) -> str:
    """The row's settings but `without`'s keys, "k=v, ..." ("as the scenario is" when none)."""
    items = [f"{k}={v}" for k, v in (row.get("overrides") or {}).items() if k not in without]
    return ", ".join(items) or "as the scenario is"


def _rate_row(label: str, rows: Sequence[Row]) -> str:
    n, k = len(rows), sum(bool(r.get("passed")) for r in rows)
    lo, hi = wilson(k, n)
    errors = sum(r.get("error") is not None for r in rows)
    return f"| {label} | {n} | {k} | {100 * k / n:.0f} % | {100 * lo:.0f}-{100 * hi:.0f} % | {errors} |"


def _groups(rows: Sequence[Row], key: Any) -> dict[Any, list[Row]]:
    out: dict[Any, list[Row]] = {}
    for r in rows:
        out.setdefault(key(r), []).append(r)
    return out


def _fmt(v: Any, spec: str = ".2f") -> str:
    return "-" if v is None else format(v, spec)


def summary_markdown(rows: Sequence[Row], info: Mapping[str, Any]) -> str:
    """The summary (module docstring) as markdown."""
    n = len(rows)
    k = sum(bool(r.get("passed")) for r in rows)
    ray = info.get("ray", {})
    lines = [f"# Sweep: {info.get('name', '?')}", ""]
    if info.get("argv"):
        lines += ["    " + " ".join(info["argv"]), ""]
    state = " (interrupted)" if info.get("interrupted") else ""
    start = ("(serial, no Ray). " if info.get("serial")
             else f"(Ray start {_fmt(info.get('ray_init_s'), '.1f')} s). ")
    lines += [f"{n} of {info.get('runs', n)} runs{state}, **{k} passed**"
              + (f" ({100 * k / n:.0f} %)" if n else "")
              + f"; {_fmt(info.get('wall_s'), '.1f')} s of wall time on {ray.get('cpus', '?')} CPUs, "
              f"{ray.get('nodes', '?')} node(s) " + start
              + "Pass: no fall and, on stairs, the trunk past the last stair.", ""]
    if not rows:
        return "\n".join(lines) + "\n"
    head = ["| variant | runs | passed | rate | 95 % interval | errors |", "|---|---|---|---|---|---|"]
    lines += ["## Pass rate per variant", "", *head]
    lines += [_rate_row(lab, g) for lab, g in _groups(rows, variant_label).items()]
    lines += ["", "## Pass rate per speed", "", *[h.replace("variant", "speed (m/s)") for h in head]]
    by_speed = _groups(rows, lambda r: r.get("speed_mps"))
    lines += [_rate_row(_fmt(s), by_speed[s]) for s in sorted(by_speed, key=lambda s: (s is None, s or 0.0))]
    pushes = [r for r in rows if r.get("push_magnitude_n") is not None]
    if pushes:
        mags = sorted({r["push_magnitude_n"] for r in pushes})
        dirs = sorted({r["push_direction_deg"] for r in pushes})
        cells = _groups(pushes, lambda r: (r["push_magnitude_n"], r["push_direction_deg"]))
        lines += ["", "## Pushes: passed/runs per magnitude (N) and direction (deg from +x towards +y)", "",
                  "| magnitude \\ direction | " + " | ".join(f"{d:g}" for d in dirs) + " |",
                  "|---" * (len(dirs) + 1) + "|"]
        for m in mags:
            c = [cells.get((m, d), []) for d in dirs]
            lines.append(f"| {m:g} | " + " | ".join(
                f"{sum(bool(r.get('passed')) for r in g)}/{len(g)}" if g else "" for g in c) + " |")
    labelled = [r for r in rows if r.get("touchdowns") is not None]
    if labelled:
        kinds: Counter[str] = Counter()
        before: Counter[str] = Counter()
        for r in labelled:
            kinds.update(r["touchdowns"])
            before.update(r.get("landings_before_fall") or [])
        total = sum(kinds.values())
        falls = [r for r in labelled if r.get("fell")]
        scuffed = sum(bool(r.get("scuffs_before_fall")) for r in falls)
        lines += ["", "## Landings on the stairs (--touchdowns)", "",
                  f"{total} landings: " + ", ".join(f"{kk} {v} ({100 * v / total:.0f} %)"
                                                    for kk, v in kinds.most_common()) if total else "none",
                  "", "in the 0.6 s before a fall: "
                  + (", ".join(f"{kk} {v}" for kk, v in before.most_common()) or "none"),
                  "", f"scuffs (mid-swing contacts): {sum(r.get('scuffs', 0) for r in labelled)} in all; "
                  f"{scuffed} of the {len(falls)} falls had one in the 0.1 s before the fall"]
    failed = [r for r in rows if not r.get("passed")]
    lines += ["", f"## Runs that did not pass ({len(failed)})", ""]
    if failed:
        lines += ["| run | seed | variant | fell at (s) | x (m) | max joint speed (rad/s) | max torque (N m) "
                  "| error |", "|---|---|---|---|---|---|---|---|"]
        for r in sorted(failed, key=lambda r: r["run"]):
            err = (r.get("error") or "").replace("|", "\\|").replace("\n", " ")
            row_cells = [r["run"], r.get("seed"), variant_label(r), _fmt(r.get("fall_time_s")),
                         _fmt(r.get("distance_x_m")), _fmt(r.get("max_abs_joint_speed_radps"), ".1f"),
                         _fmt(r.get("max_abs_torque_nm"), ".1f"), err]
            lines.append("| " + " | ".join(str(c) for c in row_cells) + " |")
    else:
        lines.append("none")
    return "\n".join(lines) + "\n"


def write_plots(rows: Sequence[Row], out_dir: Path) -> list[Path]:
    """The figures of the module docstring that the rows allow; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    ok = [r for r in rows if r.get("speed_mps") is not None]
    if ok:
        fig, ax = plt.subplots(figsize=(7, 4))
        for lab, g in _groups(ok, lambda r: variant_label(r, without=("scenario.speed",))).items():
            by_speed = _groups(g, lambda r: r["speed_mps"])
            speeds = sorted(by_speed)
            rates = [100 * sum(bool(r.get("passed")) for r in by_speed[s]) / len(by_speed[s]) for s in speeds]
            ax.plot(speeds, rates, "o-", label=f"{lab} ({len(g)} runs)")
        ax.set(xlabel="speed (m/s, largest commanded vx)", ylabel="pass rate (%)", ylim=(-5, 105))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        paths.append(out_dir / "pass_rate_per_speed.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    pushes = [r for r in rows if r.get("push_magnitude_n") is not None]
    if len({(r["push_magnitude_n"], r["push_direction_deg"]) for r in pushes}) > 1:
        cells = _groups(pushes, lambda r: (r["push_magnitude_n"], r["push_direction_deg"]))
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="polar")
        theta = [math.radians(d) for _, d in cells]
        rad = [m for m, _ in cells]
        rate = [sum(bool(r.get("passed")) for r in g) / len(g) for g in cells.values()]
        sc = ax.scatter(theta, rad, c=rate, cmap="RdYlGn", vmin=0.0, vmax=1.0, s=120, edgecolors="k")
        ax.set_ylim(0.0, 1.15 * max(rad))  # the radius of a polar plot
        fig.colorbar(sc, ax=ax, label="pass rate", shrink=0.7)
        ax.set_title("push: direction (deg, world, +x forward) and magnitude (N)", fontsize=9)
        fig.tight_layout()
        paths.append(out_dir / "push_failure_map.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """runs.jsonl -> rows (one JSON object a line)."""
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def write_report(out_dir: str | Path, rows: Sequence[Row], info: Mapping[str, Any]) -> list[Path]:
    """DIR/summary.md and DIR/plots/*.png; returns their paths."""
    out = Path(out_dir)
    (out / "summary.md").write_text(summary_markdown(rows, info))
    return [out / "summary.md", *write_plots(rows, out / "plots")]
