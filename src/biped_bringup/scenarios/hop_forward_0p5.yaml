name: hop_forward_0p5
description: Hop forward, ramp to 0.5 m/s between 0.5 s and 1.5 s, held to 5 s (the paper's hopping test speed).
duration: 5.0   # s
gait: hop
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 1.5, vx: 0.5}
seed: 0
