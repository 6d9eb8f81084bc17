# tests/test_faults_system.py: 6 s of double stance with a zero command. Long enough that the run client's
# 1 Hz progress line shows the sim between KILL_AT and the end even on a machine that runs the graph at
# 2-3x real time (a 2 s scenario could end between two progress lines); a run ends at its fault anyway.
name: stand_6s
description: stand 6 s, zero command
duration: 6.0
gait: stand
model: 3
commands:
  - {t: 0.0}
