"""Where `make setup` installs the node graph, and the mark that system tests put on themselves.

`requires_install(*paths)` skips a test module whose executables are not built (a plain `pytest` in a fresh
checkout), unless BIPED_REQUIRE_INSTALL=1 (set by `make test`, so CI): then a missing executable is a
collection error, never a silent skip.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros2_ws/install"
SIM_NODE = INSTALL / "biped_sim/lib/biped_sim/sim_node"
RECORDER_NODE = INSTALL / "biped_bringup/lib/biped_bringup/recorder_node"
GRAPH_NODES = [SIM_NODE, *(INSTALL / "biped_mpc/lib/biped_mpc" / n for n in ("estimator_node", "mpc_node",
                                                                          "lowlevel_node")), RECORDER_NODE]
BIPED = ROOT / ".venv/bin/biped"


def requires_install(*paths: Path) -> pytest.MarkDecorator:
    """skipif-mark for a module needing `paths` (default: every graph node and the biped CLI)."""
    missing = [str(p) for p in (paths or (*GRAPH_NODES, BIPED)) if not p.exists()]
    if missing and os.environ.get("BIPED_REQUIRE_INSTALL") == "1":
        raise RuntimeError(f"BIPED_REQUIRE_INSTALL=1 but not installed: {missing} (run make setup)")
    return pytest.mark.skipif(bool(missing), reason=f"not installed yet (make setup): {missing}")
