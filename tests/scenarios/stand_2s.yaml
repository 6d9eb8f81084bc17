# tests/test_controller_system.py: 2 s of double stance with a zero command (bad /cmd_vel refusal; the
# low-level watchdog test runs it with its own duration).
name: stand_2s
description: stand 2 s, zero command
duration: 2.0
gait: stand
model: 3
commands:
  - {t: 0.0}
