"""ROS-free base of every package: sim ticks and stamps (`ticks`), the lockstep gates (`lockstep`), config
fields with units and descriptions (`config`). Imports no ROS (tests/test_core_imports.py)."""
