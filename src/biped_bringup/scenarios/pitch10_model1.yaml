name: pitch10_model1
description: Paper posture test. Double stance, desired trunk pitch 10 deg from t = 0.5 s, held to 3 s, simplified model 1.
duration: 3.0   # s
gait: stand
model: 1
commands:
  - {t: 0.0}
posture:
  - {t: 0.5, pitch_deg: 10.0}
seed: 0
