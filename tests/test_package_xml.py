"""Every package.xml declares the third-party Python modules its code imports, by rosdep key (checked in
ros/rosdistro: rosdep/python.yaml and jazzy/distribution.yaml), or names them in a comment when no key
exists (osqp, daqp, imageio-ffmpeg)."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
KEYS = {  # import name -> rosdep key
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "mujoco": "python3-mujoco-pip", "pinocchio": "pinocchio", "qpsolvers": "python3-qpsolvers-pip",
    "matplotlib": "python3-matplotlib",
    "pydantic": "python3-pydantic", "rosbags": "python3-rosbags-pip", "hypothesis": "python3-hypothesis",
    "jsonschema": "python3-jsonschema", "pytest": "python3-pytest",
}
NO_KEY = {"osqp": "osqp", "daqp": "daqp", "imageio_ffmpeg": "imageio-ffmpeg"}  # named in a comment instead
PACKAGES = sorted(p.parent.name for p in REPO.glob("src/*/package.xml")
                  if (p.parent / p.parent.name).is_dir())  # the Python packages (not biped_msgs)


def _imports(paths: list[Path]) -> set[str]:
    out: set[str] = set()
    for f in paths:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_third_party_import_is_declared(pkg: str) -> None:
    xml_path = REPO / "src" / pkg / "package.xml"
    root = ET.parse(xml_path).getroot()
    exec_deps = {e.text for e in root.iter("exec_depend")}
    test_deps = {e.text for e in root.iter("test_depend")}
    text = xml_path.read_text()
    code = _imports(sorted((REPO / "src" / pkg / pkg).rglob("*.py")))
    tests = _imports(sorted((REPO / "src" / pkg / "test").rglob("*.py"))) - code
    for mod in sorted(code & set(KEYS)):
        assert KEYS[mod] in exec_deps, f"{pkg}: imports {mod}, package.xml lacks <exec_depend>{KEYS[mod]}"
    for mod in sorted(tests & set(KEYS)):
        assert KEYS[mod] in test_deps | exec_deps, f"{pkg}: tests import {mod}: <test_depend>{KEYS[mod]}"
    for mod in sorted((code | tests) & set(NO_KEY)):
        assert "no rosdep key exists for: " in text and NO_KEY[mod] in text, f"{pkg}: {mod} not named"
