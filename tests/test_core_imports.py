"""The core never imports ROS: every module of src/<pkg>/<pkg>/ except the node shells is scanned with `ast`.

Shells, which may import rclpy and message packages: `*_node.py` (one node per file), `*container.py` (a
process running several of those nodes: biped_mpc's controller_container, biped_bringup's sim_container),
`cli.py`, `ros_io.py` (the nodes' message <-> numpy adapters) and the shell package `src/biped_ros/`.
Everything else (simulator, MPC, gait, estimator, launcher, metrics, ...) is core and must import none of
rclpy, a message/service/interface package (`*_msgs`, `*_srvs`, `*_interfaces`), the rosidl runtime, and
must not import a node module (that would pull ROS in transitively). `rosbags` (pure Python) is allowed.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FORBIDDEN_EXACT = {"rclpy", "rosidl_runtime_py", "launch", "launch_ros"}
FORBIDDEN_SUFFIXES = ("_msgs", "_srvs", "_interfaces")


def is_shell(path: Path) -> bool:
    """Node shells, the CLI and the shell package biped_ros are allowed to talk ROS."""
    if "biped_ros" in path.parts:
        return True
    return path.name.endswith(("_node.py", "container.py")) or path.name in ("cli.py", "ros_io.py")


def core_modules(repo: Path = REPO) -> list[Path]:
    """Every .py of src/<pkg>/<pkg>/ (the Python package inside each ROS package) that is not a shell."""
    files: list[Path] = []
    for ros_pkg in sorted((repo / "src").iterdir()):
        py_pkg = ros_pkg / ros_pkg.name
        if py_pkg.is_dir():
            files += [p for p in sorted(py_pkg.rglob("*.py")) if not is_shell(p)]
    return files


def _forbidden(module: str) -> str | None:
    """The reason `module` (dotted, absolute) may not be imported by core code, or None."""
    top = module.split(".")[0]
    if top in FORBIDDEN_EXACT or top.endswith(FORBIDDEN_SUFFIXES):
        return f"ROS package '{top}'"
    if module.split(".")[-1].endswith("_node"):
        return f"node module '{module}'"
    return None


def _resolve(node: ast.ImportFrom, path: Path) -> list[str]:
    """Absolute dotted names an ImportFrom brings in (relative imports resolved against `path`)."""
    if node.level == 0:
        base = node.module or ""
    else:
        # the package path of `path`, walking up while __init__.py exists
        pkg: list[str] = []
        d = path.parent
        while (d / "__init__.py").exists():
            pkg.insert(0, d.name)
            d = d.parent
        pkg = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
        base = ".".join(pkg + ([node.module] if node.module else []))
    names = [base] if base else []
    names += [f"{base}.{a.name}" if base else a.name for a in node.names if a.name != "*"]
    return names


def violations(path: Path) -> list[str]:
    """Human-readable list of forbidden imports in one file: 'file:line: imports X (reason)'."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[str] = []
    for node in ast.walk(tree):
        modules: list[str] = []
        if isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            modules = _resolve(node, path)
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and (
                (isinstance(node.func, ast.Name) and node.func.id == "__import__")
                or (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
            )
        ):
            modules = [node.args[0].value]
        for m in modules:
            reason = _forbidden(m)
            if reason:
                found.append(f"{path}:{node.lineno}: imports {m} ({reason})")
                break
    return found


def test_there_is_core_to_scan() -> None:
    assert core_modules(), "no core module found under src/*/<pkg>/: the scan would pass vacuously"


@pytest.mark.parametrize("path", core_modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_core_module_imports_no_ros(path: Path) -> None:
    assert violations(path) == []


def test_checker_catches_planted_violations(tmp_path: Path) -> None:
    pkg = tmp_path / "src" / "demo_pkg" / "demo_pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    bad = pkg / "planted.py"
    bad.write_text(
        "import os\n"
        "import rclpy\n"
        "from rclpy.node import Node\n"
        "from std_msgs.msg import String\n"
        "import biped_msgs.msg as bm\n"
        "from . import thing_node\n"
        "from .thing_node import main\n"
        "import importlib\n"
        "geo = importlib.import_module('geometry_msgs.msg')\n"
        "import rosbags.rosbag2\n"
        "import numpy as np\n"
        "def f():\n"
        "    from sensor_msgs.msg import JointState\n"
    )
    (pkg / "thing_node.py").write_text("import rclpy\n")
    (pkg / "clean.py").write_text("import numpy\nimport rosbags\nfrom dataclasses import dataclass\n")

    found = violations(bad)
    lines = sorted(int(re.search(r":(\d+): imports ", v).group(1)) for v in found)
    assert lines == [2, 3, 4, 5, 6, 7, 9, 13], found
    assert violations(pkg / "clean.py") == []
    # the scan skips node shells and finds the planted core module
    scanned = {p.name for p in core_modules(tmp_path)}
    assert scanned == {"__init__.py", "planted.py", "clean.py"}
