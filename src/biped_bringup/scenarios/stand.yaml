name: stand
description: Double stance, zero command, 3 s. The baseline every controller must pass.
duration: 3.0   # s
gait: stand
model: 3
commands:
  - {t: 0.0}
seed: 0
