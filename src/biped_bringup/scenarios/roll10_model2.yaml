name: roll10_model2
description: Paper posture test. Double stance, desired trunk roll 10 deg from t = 0.5 s, held to 3 s, simplified model 2.
duration: 3.0   # s
gait: stand
model: 2
commands:
  - {t: 0.0}
posture:
  - {t: 0.5, roll_deg: 10.0}
seed: 0
