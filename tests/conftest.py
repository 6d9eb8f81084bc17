"""Shared set-up of the system tests: `installed` (tests/installed.py) is importable from every test file."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
