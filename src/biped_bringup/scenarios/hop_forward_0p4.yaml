name: hop_forward_0p4
description: Hop forward, ramp to 0.4 m/s between 0.5 s and 1.5 s, held to 5 s.
duration: 5.0   # s
gait: hop
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 1.5, vx: 0.4}
seed: 0
