name: stairs_1p0
description: >
  The paper's stairs: 2.4 m of 8 stairs of 0.30 m, heights 0.020-0.075 m above the floor, at most
  0.055 m between consecutive stairs (0.040 m from the floor to the first, 0.025 m back down after the
  last), starting at x = 1.0 m; walk ramped to 1.0 m/s between 0.5 s and 2.0 s, held to 6 s.
duration: 6.0   # s
gait: walk
model: 3
terrain:
  stairs:
    start_x: 1.0            # m
    steps:                  # m; height above the floor
      - {length: 0.30, height: 0.040}
      - {length: 0.30, height: 0.075}
      - {length: 0.30, height: 0.020}
      - {length: 0.30, height: 0.060}
      - {length: 0.30, height: 0.030}
      - {length: 0.30, height: 0.070}
      - {length: 0.30, height: 0.045}
      - {length: 0.30, height: 0.025}
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.5, vx: 0.0}
  - {t: 2.0, vx: 1.0}
seed: 0
