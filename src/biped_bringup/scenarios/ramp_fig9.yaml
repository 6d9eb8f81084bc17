name: ramp_fig9
description: >
  The velocity ramp of the paper's Fig. 9. 0 m/s until 0.6 s, linear to 0.6 m/s at 1.5 s, held to 3.0 s,
  then rising again until 3.9 s. The paper's figure does not state the final value; we choose 1.0 m/s
  (the same slope of 0.44 m/s^2 as the first ramp would give 1.0 m/s after 0.9 s), held to 5 s.
duration: 5.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.6, vx: 0.0}
  - {t: 1.5, vx: 0.6}
  - {t: 3.0, vx: 0.6}
  - {t: 3.9, vx: 1.0}
seed: 0
