"""Shared set-up of the system tests.

- `installed` (tests/installed.py) is importable from every test file.
- One ROS_DOMAIN_ID allocator, :func:`hold_ros_domain`: a domain id in DOMAIN_IDS that no other holder on
  this machine has, held with an exclusive ``flock`` on ``/tmp/biped_ros_domain_<id>.lock`` (released when
  the holder ends, also when it is killed), so concurrently running pytest processes never share a DDS
  domain. Fixtures: ``ros_domain`` (one test; sets ROS_DOMAIN_ID in os.environ for the test, so every
  process it starts inherits it) and ``ros_domain_module`` (one module, e.g. under a module-scoped run).
- One graph run, the ``graph_run`` fixture (module scope, on ``ros_domain_module``): ``graph_run(scenario,
  out, ...)`` is ``biped run`` in this process (``runner.run`` with the CLI's ROS client: the same
  :class:`runner.GraphSession` and report), returning a :class:`GraphRun`.
"""

from __future__ import annotations

import fcntl
import itertools
import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

# Not 0 (a user's default domain) nor 77 (scripts/run_paper_scenarios.sh); Fast DDS's port mapping allows
# ids up to 232.
DOMAIN_IDS = range(101, 230)
LOCK_DIR = Path("/tmp")
_allocations = itertools.count()


@contextmanager
def hold_ros_domain() -> Iterator[int]:
    """Hold a ROS_DOMAIN_ID free on this machine until the block ends (module docstring). The search starts
    at an offset from the pid and the number of earlier allocations of this process, so concurrent
    processes rarely try the same id first and consecutive tests do not reuse one."""
    n = len(DOMAIN_IDS)
    start = os.getpid() * 7 + next(_allocations)
    for i in range(n):
        domain = DOMAIN_IDS[(start + i) % n]
        f = open(LOCK_DIR / f"biped_ros_domain_{domain}.lock", "a")  # noqa: SIM115 (held across the yield)
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
        return
    raise RuntimeError(f"every ROS_DOMAIN_ID in {DOMAIN_IDS} is held by another process")


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """A domain of this test's own, set as ROS_DOMAIN_ID in os.environ for the test."""
    with hold_ros_domain() as domain:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        yield str(domain)


@pytest.fixture(scope="module")
def ros_domain_module() -> Iterator[str]:
    """A domain of this module's own, set as ROS_DOMAIN_ID in os.environ while the module's tests run."""
    with hold_ros_domain() as domain, pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        yield str(domain)


@dataclass
class GraphRun:
    """The result of one :func:`graph_run`: run directory (bag/, logs/, metrics.json), exit code of
    ``biped run``, and what it printed."""

    out: Path
    code: int
    output: str

    @property
    def metrics(self) -> dict[str, Any]:
        return json.loads((self.out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def graph_run(ros_domain_module: str) -> Callable[..., GraphRun]:
    """``graph_run(scenario, out, sync="lockstep", video=False, plots=False, timeout_s=400.0,
    video_size=None, compose=(), overrides=None, record_in_sim=False)``: the node graph runs ``scenario`` (a
    YAML path) on this module's domain, as ``biped run SCENARIO --out OUT [--compose NODES]
    [--record-in-sim]`` does (``overrides``: {node:
    {parameter: value}} over the params files); a run without done or fall within ``timeout_s`` s wall
    ends with code 1."""

    def run(scenario: str | Path, out: str | Path, sync: str = "lockstep", video: bool = False,
            plots: bool = False, timeout_s: float = 400.0,
            video_size: tuple[int, int] | None = None, compose: tuple[str, ...] = (),
            overrides: dict[str, dict[str, Any]] | None = None, record_in_sim: bool = False) -> GraphRun:
        from biped_bringup.cli import RosRunClient
        from biped_bringup.runner import run as run_scenario

        lines: list[str] = []
        code = run_scenario(scenario, out, RosRunClient(), sync=sync, video=video, echo=lines.append,
                            plots=plots, timeout_s=timeout_s, video_size=video_size, compose=compose,
                            overrides=overrides, record_in_sim=record_in_sim)
        return GraphRun(Path(out), code, "\n".join(lines))

    return run
