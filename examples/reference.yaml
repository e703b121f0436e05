# Reference campaign (docs/domain.md §4-§6): every catalog fault at its reference injection (the catalog defaults),
# injected 10 s into the level phase and 10 s into the glide phase, against fault-free baselines.
#   uavsim campaign run examples/reference.yaml --out data/reference
# `tests/test_campaign.py` checks that this file lists every id of `uavsim faults`.
name: reference
description: every catalog fault at its reference injection, level and glide phases
mission: reference
seed: 20240601
repetitions: 1
phases: [level, glide]
onset_offset_s: 10.0
baselines: true
faults:
  # GPS
  - id: gps.spoofing          # lat/lon shifted by 0.05 deg (about 5 km)
  - id: gps.weak_signal       # satellites 15 -> 12
  - id: gps.weaker_signal     # satellites 15 -> 7
  - id: gps.interruption      # GPS signal cut
  # IMU
  - id: imu.multiplicative    # gain 1.2 on x, 1.3 on z, y normal
  - id: imu.bias              # 3 deg on x, 5 deg on z, y normal
  - id: imu.drift             # drifts for 40 s
  - id: imu.transient         # discrete jump
  - id: imu.disconnection     # IMU feedback lost: the loop runs open
  # air data and magnetometer
  - id: airspeed.bias
  - id: baro.bias
  - id: mag.bias
  # servos
  - id: servo.bias            # all surfaces -2 deg
  - id: servo.stuck           # held at the last normal angle
  - id: servo.loose           # gain 0.9 with free play
  - id: servo.damage          # gain 0.8
  - id: servo.jitter          # intermittent disturbance
