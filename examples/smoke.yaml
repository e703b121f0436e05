# A small, fast campaign for tests: 3 faults on the short mission, one phase, with a baseline.
name: smoke
description: fast check of the campaign pipeline
mission: short
seed: 1
phases: [level]
onset_offset_s: 5.0
faults:
  - id: gps.spoofing
  - id: imu.bias
    params: {signal: rate}   # gyro bias: acts on every bench, ArduPilot's included (docs/faults.md, links)
  - id: servo.damage
    params: {gain: 0.7}
