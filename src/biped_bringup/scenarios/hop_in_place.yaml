name: hop_in_place
description: Hopping gait (both feet together) with a zero velocity command, 4 s.
duration: 4.0   # s
gait: hop
model: 3
commands:
  - {t: 0.0}
seed: 0
