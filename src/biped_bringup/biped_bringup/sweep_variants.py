"""The variants of a sweep (`biped sweep`): seeds times grid points, each one scenario and its node overrides,
and what counts as a pass. Pure: no Ray, no rclpy, no wall clock.

A variant is a seed (or None: the scenario's own) and a list of ``NODE.PARAM=VALUE`` settings: the sweep's
``--set`` items, then its grid point (one value of each ``--grid`` key). Settings of the nodes
(``mpc_node``, ``lowlevel_node``, ``estimator_node``, ``sim_node``; ``shared``: each node that reads the
parameter) become the plain loop's overrides, parsed
and checked by ``loop_runner.parse_overrides`` / ``controller_config`` exactly as ``biped loop --set``; the
pseudo-nodes ``scenario`` and ``push`` change the scenario file's mapping before it is validated
(:data:`SCENARIO_PARAMS`). A seed replaces the scenario's ``seed`` and, where it has one,
``terrain.random_stairs.seed``.

Pass: the run did not fall and, on stairs, the trunk ended beyond the last stair (``distance_x_m`` above the
terrain's ``end_x``, m), the rule of the random-stairs pass rates.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from biped_sim.terrain import terrain_from_dict

from biped_bringup.loop_runner import parse_overrides
from biped_bringup.scenario import Scenario, ScenarioError, scenario_from_dict

SCENARIO_PARAMS: dict[str, str] = {
    "scenario.duration": "s, the scenario's duration",
    "scenario.speed": "m/s, the command profile's vx scaled so that its largest |vx| is this value",
    "push.magnitude": "N, horizontal force of every push (its direction kept; +x when it had none)",
    "push.direction_deg": "deg, horizontal direction of every push, from world +x towards +y",
    "push.t": "s, start of every push",
    "push.duration": "s, duration of every push",
}
PSEUDO_NODES: tuple[str, ...] = ("scenario", "push")


def parse_seeds(text: str) -> list[int]:
    """"A-B" (inclusive), "A" or "A,B,C" -> the seeds; ValueError otherwise."""
    out: list[int] = []
    try:
        for part in text.split(","):
            a, dash, b = part.strip().partition("-")
            lo, hi = int(a), int(b) if dash else int(a)
            if lo < 0 or hi < lo:
                raise ValueError
            out += range(lo, hi + 1)
    except ValueError:
        raise ValueError(f"--seeds {text!r}: expected A-B (0 <= A <= B), A, or A,B,...") from None
    return out


def split_values(text: str) -> list[str]:
    """"0.1,0.2,[1, 2]" -> ["0.1", "0.2", "[1, 2]"]: commas inside brackets or braces do not split."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    parts.append(cur.strip())
    return parts


def parse_grid(items: Sequence[str]) -> list[tuple[str, list[str]]]:
    """["mpc_node.x=0.1,0.2", ...] -> [("mpc_node.x", ["0.1", "0.2"]), ...] (values still YAML text);
    ValueError on a malformed item, an empty value or a key given twice."""
    out: list[tuple[str, list[str]]] = []
    for item in items:
        key, sep, values = item.partition("=")
        node, dot, param = key.partition(".")
        vals = split_values(values)
        if not sep or not dot or not node or not param or "" in vals:
            raise ValueError(f"--grid {item!r}: expected NODE.PARAM=V1,V2,..., e.g. push.magnitude=30,60,90")
        if key in (k for k, _ in out):
            raise ValueError(f"--grid {key} is given twice")
        out.append((key, vals))
    return out


@dataclass(frozen=True)
class Variant:
    """One run of a sweep. run: its index; seed: None keeps the scenario's; settings: NODE.PARAM=VALUE."""

    run: int
    seed: int | None
    settings: tuple[str, ...]

    def overrides(self) -> dict[str, Any]:
        """{"NODE.PARAM": parsed value} of the settings (a later setting of a key wins)."""
        return {f"{n}.{p}": v for n, params in parse_overrides(list(self.settings)).items()
                for p, v in params.items()}


def expand(seeds: Sequence[int] | None, sets: Sequence[str], grid: Sequence[tuple[str, list[str]]]
           ) -> list[Variant]:
    """Every seed times every grid point (seed outer, so an interrupted sweep has all grid points of its first
    seeds); the `sets` apply to all, before the grid point's settings."""
    points = list(itertools.product(*[[f"{k}={v}" for v in vals] for k, vals in grid]))
    seed_list: list[int | None] = list(seeds) if seeds is not None else [None]
    return [Variant(i, seed, (*sets, *point))
            for i, (seed, point) in enumerate(itertools.product(seed_list, points))]


def _scale_speed(d: dict[str, Any], speed: float) -> None:
    cmds = d.get("commands") or []
    peak = max((abs(float(c.get("vx", 0.0))) for c in cmds), default=0.0)
    if peak == 0.0:
        raise ScenarioError("scenario.speed: the scenario's command profile has no vx to scale")
    for c in cmds:
        c["vx"] = float(c.get("vx", 0.0)) * speed / peak


def _set_pushes(d: dict[str, Any], push: Mapping[str, Any]) -> None:
    pushes = d.get("pushes") or []
    if not pushes:
        raise ScenarioError(f"push.{next(iter(push))}: the scenario has no pushes")
    for p in pushes:
        f = [float(x) for x in p["force"]]
        mag = math.hypot(f[0], f[1])
        direction = math.atan2(f[1], f[0]) if mag > 0.0 else 0.0
        mag = float(push.get("magnitude", mag))
        if "direction_deg" in push:
            direction = math.radians(float(push["direction_deg"]))
        p["force"] = [mag * math.cos(direction), mag * math.sin(direction), f[2]]
        for k in ("t", "duration"):
            if k in push:
                p[k] = push[k]


def variant_scenario(raw: Mapping[str, Any], variant: Variant, default_name: str = "scenario"
                     ) -> tuple[Scenario, dict[str, dict[str, Any]]]:
    """The variant's scenario (from the scenario file's mapping `raw`) and its node overrides ({node: {param:
    value}}, for run_scenario_loop). ScenarioError / ValueError on a bad setting."""
    d = copy.deepcopy(dict(raw))
    if variant.seed is not None:
        d["seed"] = variant.seed
        rs = (d.get("terrain") or {}).get("random_stairs")
        if isinstance(rs, dict):
            rs["seed"] = variant.seed
    ov = parse_overrides(list(variant.settings))
    scen, push = ov.pop("scenario", {}), ov.pop("push", {})
    unknown = sorted(({f"scenario.{k}" for k in scen} | {f"push.{k}" for k in push}) - SCENARIO_PARAMS.keys())
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown; the scenario's settings are {', '.join(SCENARIO_PARAMS)}")
    if "duration" in scen:
        d["duration"] = scen["duration"]
    if "speed" in scen:
        _scale_speed(d, float(scen["speed"]))
    if push:
        _set_pushes(d, push)
    return scenario_from_dict(d, default_name=default_name), ov


def variant_fields(scenario: Scenario) -> dict[str, Any]:
    """What a row says of its scenario: speed_mps (largest |vx| of the command profile, m/s), the first
    push's horizontal push_magnitude_n (N) and push_direction_deg (deg, [0, 360) from +x towards +y), None
    without pushes."""
    speed = max((abs(c.vx) for c in scenario.commands), default=0.0)
    out: dict[str, Any] = {"speed_mps": round(speed, 9), "push_magnitude_n": None, "push_direction_deg": None}
    if scenario.pushes:
        fx, fy, _ = scenario.pushes[0].force
        out["push_magnitude_n"] = round(math.hypot(fx, fy), 6)
        out["push_direction_deg"] = round(math.degrees(math.atan2(fy, fx)) % 360.0, 6) % 360.0
    return out


def passed(metrics: Mapping[str, Any], scenario: Scenario) -> bool:
    """Not fallen and, on stairs, past the last stair (module docstring)."""
    if metrics["fell"]:
        return False
    terrain = terrain_from_dict(dict(scenario.terrain) or None)
    return terrain.is_flat or metrics["distance_x_m"] > terrain.end_x
