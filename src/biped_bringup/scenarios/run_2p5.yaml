name: run_2p5
description: Running gait (flight phases), ramp to 2.5 m/s between 0.5 s and 2.5 s, held to 5 s.
duration: 5.0   # s
gait: run
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 2.5, vx: 2.5}
seed: 0
