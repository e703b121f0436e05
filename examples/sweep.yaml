# Amplitude sweep: how the effect grows with the fault's magnitude (docs/domain.md §6, "magnitudes").
# One run per swept value and phase; the matrix cell shows the worst, summary.json keeps every run.
name: amplitude-sweep
description: IMU roll-attitude bias and servo damage at growing magnitudes
mission: reference
seed: 7
phases: [level, glide]
onset_offset_s: 10.0
faults:
  - id: imu.bias
    channels: [x]
    params: {signal: attitude}
    sweep:
      bias_x: [1.0, 2.0, 3.0, 5.0, 8.0]        # deg
  - id: servo.damage
    channels: [front_left_aileron, front_right_aileron, left_ruddervator, right_ruddervator]
    sweep:
      gain: [0.9, 0.8, 0.7, 0.6, 0.5]
  - id: gps.spoofing
    phases: [level]
    sweep:
      lat_offset_deg: [0.001, 0.01, 0.05]
      lon_offset_deg: [0.0, 0.05]               # 3 x 2 = 6 combinations
