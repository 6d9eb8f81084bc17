"""The params files and the one way to find and read them (nodes, plain loop, benchmarks, launcher).

`config/shared.yaml` holds, in its `/**` block, the values several nodes read (mpc_dt, sync, the swing
curve); every node loads it before its own `config/<node>.yaml`, which holds what only that node reads.
Both hold only values that differ from the defaults: every parameter, with its default, unit and meaning,
is written once on its config dataclass and listed in docs/PARAMETERS.md (`biped params`).

The files are package data of biped_bringup (installed by colcon into the package and into
share/biped_bringup/config/); `config_dir()` is that folder. Core module: no ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from biped_core.config import ConfigError, config_from_params, param_specs

SHARED_FILE = "shared.yaml"
SHARED_KEY = "/**"


def node_config_classes() -> dict[str, type]:
    """Node name -> its config dataclass (the parameters it declares)."""
    from biped_mpc.params import NODE_CONFIGS
    from biped_sim.node_config import SimNodeConfig

    from biped_bringup.bagio import RecorderConfig
    from biped_bringup.foxglove_view import FoxgloveNodeConfig

    return {**NODE_CONFIGS, "sim_node": SimNodeConfig, "recorder_node": RecorderConfig,
            "foxglove_node": FoxgloveNodeConfig}


def config_dir() -> Path:
    """The folder of the shipped params files (biped_bringup's package data `config/`)."""
    return Path(str(resources.files("biped_bringup") / "config"))


def _block(path: Path, key: str) -> dict[str, Any]:
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of node names to ros__parameters")
    block = data.get(key) or {}
    params = block.get("ros__parameters") if isinstance(block, dict) else None
    return dict(params or {})


def shared_params(directory: Path | None = None) -> dict[str, Any]:
    """The `/**` ros__parameters of shared.yaml ({} if there is none)."""
    p = (directory or config_dir()) / SHARED_FILE
    return _block(p, SHARED_KEY) if p.is_file() else {}


def own_params(node: str, directory: Path | None = None) -> dict[str, Any]:
    """The `/<node>` ros__parameters of <node>.yaml ({} if there is none)."""
    p = (directory or config_dir()) / f"{node}.yaml"
    return _block(p, f"/{node}") if p.is_file() else {}


def params_files(node: str, directory: Path | None = None) -> list[Path]:
    """The params files a node is started with, in order: shared.yaml, then <node>.yaml (those that exist)."""
    d = directory or config_dir()
    return [p for p in (d / SHARED_FILE, d / f"{node}.yaml") if p.is_file()]


def node_params(node: str, directory: Path | None = None) -> dict[str, Any]:
    """What the node reads from its params files: the shared values it declares, then its own."""
    cls = node_config_classes()[node]
    names = {s.name for s in param_specs(cls)}
    shared = {k: v for k, v in shared_params(directory).items() if k in names}
    return {**shared, **own_params(node, directory)}


def node_config(node: str, overrides: Mapping[str, Any] | None = None, directory: Path | None = None) -> Any:
    """The config the node runs with: its params files, then `overrides` (ConfigError on an unknown name)."""
    cls = node_config_classes()[node]
    return config_from_params(cls, {**node_params(node, directory), **dict(overrides or {})})


def readers() -> dict[str, list[str]]:
    """Parameter name -> the nodes that declare it."""
    out: dict[str, list[str]] = {}
    for node, cls in node_config_classes().items():
        for s in param_specs(cls):
            out.setdefault(s.name, []).append(node)
    return out


def check_params_files(directory: Path | None = None) -> list[str]:
    """What is wrong with a folder of params files, one sentence each ([] when nothing is):

    a key no node declares (in shared.yaml) or that is not the node's parameter (in <node>.yaml); a key
    several nodes read set in one node's file instead of shared.yaml; a shared.yaml key only one node reads;
    a value equal to the default (a default written twice); a value its config refuses; the same name with
    different defaults, units or descriptions in two nodes' configs."""
    d = directory or config_dir()
    problems: list[str] = []
    classes = node_config_classes()
    specs = {node: {s.name: s for s in param_specs(cls)} for node, cls in classes.items()}
    who = readers()
    for name, nodes in who.items():
        variants = {specs[n][name] for n in nodes}
        if len({(s.default, s.unit, s.description, s.choices) for s in variants}) > 1:
            problems.append(f"parameter {name!r} is declared differently by {nodes}: one field must "
                            "define it")
    for key, value in shared_params(d).items():
        nodes = who.get(key, [])
        if not nodes:
            problems.append(f"{SHARED_FILE}: {key!r} is no node's parameter")
            continue
        if len(nodes) == 1:
            problems.append(f"{SHARED_FILE}: {key!r} is read by {nodes[0]} only: set it in {nodes[0]}.yaml")
        if _same(value, specs[nodes[0]][key].default):
            problems.append(f"{SHARED_FILE}: {key!r} = {value!r} restates the default: remove it")
    for node in classes:
        for key, value in own_params(node, d).items():
            if key not in specs[node]:
                problems.append(f"{node}.yaml: {key!r} is not a parameter of {node}")
                continue
            if len(who[key]) > 1:
                problems.append(f"{node}.yaml: {key!r} is read by {who[key]}: set it once in {SHARED_FILE}")
            if _same(value, specs[node][key].default):
                problems.append(f"{node}.yaml: {key!r} = {value!r} restates the default: remove it")
        try:  # the values it knows (unknown ones are reported above)
            known = {k: v for k, v in node_params(node, d).items() if k in specs[node]}
            config_from_params(classes[node], known)
        except (ValueError, TypeError) as e:
            problems.append(f"{node}: its params files give a config it refuses: {e}")
    return problems


def _same(value: Any, default: Any) -> bool:
    if isinstance(default, tuple):
        return isinstance(value, (list, tuple)) and list(value) == list(default)
    return type(value) is type(default) and value == default or (
        isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool)
        and float(value) == default)


def parameters_markdown() -> str:
    """docs/PARAMETERS.md: every node's parameters with default, unit and description (generated)."""
    lines = ["# Node parameters", "",
             "Generated from the config dataclasses by `biped params --markdown > docs/PARAMETERS.md`",
             "(`src/biped_bringup/test/test_config_files.py` fails when it is out of date). Defaults are the",
             "shipped parameter set; set a different value in `src/biped_bringup/config/<node>.yaml`, or in",
             "`shared.yaml` for a parameter several nodes read (marked *shared*), or for one run with",
             "`biped loop SCENARIO --set NODE.NAME=VALUE` or `--ros-args -p NAME:=VALUE`.", ""]
    who = readers()
    for node, cls in node_config_classes().items():
        lines += [f"## {node}", "", "| parameter | default | unit | description |", "|---|---|---|---|"]
        for s in param_specs(cls):
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            shared = " *shared*" if len(who[s.name]) > 1 else ""
            text = s.description + (f" (one of {' / '.join(map(str, s.choices))})" if s.choices else "")
            value = yaml.safe_dump(default, default_flow_style=True, width=10**6)
            value = value.strip().removesuffix("...").strip()
            lines.append(f"| `{s.name}`{shared} | `{value}` | {s.unit} | {text.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)
