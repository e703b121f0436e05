# Critical-amplitude search (docs/campaigns.md): per fault x phase, bisect one parameter for the amplitude at
# which the outcome first reaches `degraded` and `mission_failed`, instead of flying a fixed sweep grid.
# A probe has crossed when at least `fraction` of its repetitions have; every probe flies all repetitions
# and is judged against the repetition's baseline. Amplitudes are in the parameter's catalog unit.
name: critical-amplitudes
description: critical amplitudes of imu.bias (roll), servo.damage and gps.spoofing in level and glide
mission: short
seed: 7
repetitions: 3
phases: [level, glide]
onset_offset_s: 5.0
faults:
  - id: imu.bias
    channels: [x]                  # x axis of the attitude signal: roll
    params: {signal: attitude}
    critical: {param: bias_x, lower: 0.0, upper: 16.0, tolerance: 0.5, boundaries: [degraded, mission_failed]}
  - id: servo.damage               # every surface's transmission gain falls: lower is worse
    critical: {param: gain, lower: 0.0, upper: 1.0, tolerance: 0.05, boundaries: [degraded, mission_failed]}
  - id: gps.spoofing               # a sudden northward position jump (1e-4 deg of latitude ~ 11 m)
    params: {lon_offset_deg: 0.0}
    critical:
      param: lat_offset_deg
      lower: 0.0
      upper: 0.0008
      tolerance: 0.00005
      boundaries: [degraded, mission_failed]
