"""Repair the include paths that the ROS 2 message wheels export to CMake.

The wheels' `share/<pkg>/cmake/*__rosidl_generator_pyExport.cmake` files name the Python and numpy include
folders of the machine that built them (`/opt/python/cp3XX-cp3XX/...`). CMake's generate step rejects them
("includes non-existent path"), so a custom message package cannot be built against them. This script
rewrites each such entry of `INTERFACE_INCLUDE_DIRECTORIES` to this interpreter's include folders:
a numpy include path to `numpy.get_include()`, any other to `sysconfig.get_paths()['include']`.

Idempotent: a file whose paths already exist is left untouched. Run it with the venv's Python:

    .venv/bin/python scripts/repair_wheel_cmake.py [PREFIX]    # PREFIX defaults to sys.prefix
"""

from __future__ import annotations

import argparse
import re
import sys
import sysconfig
from pathlib import Path

import numpy

_INCLUDES = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')


def repaired_paths(paths: str, python_include: str, numpy_include: str) -> str:
    """Return the `;`-separated include list with every non-existent Python/numpy path replaced."""
    out = []
    for p in paths.split(";"):
        if p and not Path(p).exists() and p.startswith("/opt/python/"):
            p = numpy_include if "numpy" in p else python_include
        out.append(p)
    return ";".join(out)


def repair(prefix: Path) -> tuple[int, int]:
    """Repair every export file under `prefix`/share; return (files seen, files rewritten)."""
    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    seen = changed = 0
    for f in sorted(prefix.glob("share/*/cmake/*__rosidl_generator_pyExport.cmake")):
        seen += 1
        text = f.read_text()
        new = _INCLUDES.sub(
            lambda m: m.group(1) + repaired_paths(m.group(2), python_include, numpy_include) + m.group(3),
            text,
        )
        if new != text:
            f.write_text(new)
            changed += 1
    return seen, changed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("prefix", nargs="?", default=sys.prefix, help="venv prefix (default: sys.prefix)")
    prefix = Path(parser.parse_args().prefix)
    seen, changed = repair(prefix)
    if seen == 0:
        print(
            f"repair_wheel_cmake: no *__rosidl_generator_pyExport.cmake under {prefix}/share", file=sys.stderr
        )
        return 1
    print(f"repair_wheel_cmake: {changed} of {seen} export files rewritten under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main())
