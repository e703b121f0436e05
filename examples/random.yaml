# Random campaign: random onset time, random location (channel) and random mode, over repetitions.
# Every draw comes from the campaign seed: re-running the file reproduces every run exactly.
name: random
description: random onset, random channel, random mode
mission: reference
seed: 12345
repetitions: 4
phases: [level, glide]
onset_offset_s: {min: 2.0, max: 40.0}          # random onset inside the phase, drawn per run
faults:
  # random location: one servo drawn per run
  - id: servo.stuck
    channels: random
  # random mode among the IMU faults, random axis
  - random_of: [imu.bias, imu.drift, imu.transient, imu.multiplicative]
    channels: random
  # random mode among the GPS faults, random time after launch instead of a phase
  - random_of: [gps.spoofing, gps.weak_signal, gps.weaker_signal, gps.interruption]
    onset_time_s: {min: 30.0, max: 150.0}
