name: random_stairs_1p6
description: >
  Blind walking over random stairs within the paper's bounds (2.4 m of stairs 0.020-0.075 m high, at most
  0.055 m between neighbours, biped_sim.terrain.random_stairs) from x = 1.0 m, walk ramped to 1.6 m/s
  between 0.5 s and 2.0 s, held to 4.5 s: the run of the random-stairs pass rates
  (biped_bringup.scenario.random_stairs_walk(seed, 1.6)). For sweeps: `biped sweep` with --seeds replaces
  both seeds; --set scenario.speed=V (with scenario.duration=2+4/V) gives another speed.
duration: 4.5   # s
gait: walk
model: 3
terrain:
  random_stairs: {seed: 0, start_x: 1.0}   # m
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.5, vx: 0.0}
  - {t: 2.0, vx: 1.6}
seed: 0
