"""ROS-free base of every package: sim ticks and stamps (`ticks`), the lockstep gates (`lockstep`), config
fields with units and descriptions (`config`), the array types of the annotations (`arrays`). Imports no
ROS (tests/test_core_imports.py)."""
