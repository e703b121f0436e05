# Training campaign of the default diagnoser (`make diagnoser`, docs/diagnosis.md §5).
# Its seeds, onset offsets, amplitudes, channels and winds never occur in examples/diagnosis-test.yaml:
#   seed 101; onsets 2-20 s into the phase (test: 21-40 s); winds from 0-180 deg (test: 180-360 deg);
#   single channels/axes (test: other channels and combinations); amplitudes on a grid the test avoids.
# 24 repetitions, each a fresh seed and weather draw, each flying 20 of the lines' combinations below.
name: diagnosis-train
description: Training runs for the default diagnoser (component, mode and channel of every catalog fault)
mission: reference
seed: 101
repetitions: 24
sample: 20
phases: [climb, level, glide]
onset_offset_s: {min: 2.0, max: 20.0}
weather:
  wind_speed_mps: {min: 0.0, max: 5.0}
  wind_from_deg: {min: 0.0, max: 180.0}
  turbulence: [none, light]
faults:
  # ---------------------------------------------------------------- GPS
  - id: gps.spoofing
    channels: [lat, lon]
    sweep: {lat_offset_deg: [0.03, -0.06], lon_offset_deg: [0.04, -0.05], ramp_s: [0.0, 90.0]}
  - id: gps.weak_signal
    sweep: {satellites: [10, 12]}
  - id: gps.weaker_signal
    sweep: {satellites: [4, 6]}
  - id: gps.interruption
  - id: gps.interruption
    duration_s: 30.0
  # ---------------------------------------------------------------- IMU (single axes)
  - {id: imu.bias, channels: [x], sweep: {bias_x: [2.0, -4.0]}}
  - {id: imu.bias, channels: [z], sweep: {bias_z: [3.0, -6.5]}}
  - {id: imu.bias, channels: [y], params: {signal: rate}, sweep: {bias_y: [1.5, -2.5]}}
  - {id: imu.multiplicative, channels: [x], sweep: {gain_x: [1.15, 1.35]}}
  - {id: imu.multiplicative, channels: [z], sweep: {gain_z: [1.15, 1.35]}}
  - {id: imu.multiplicative, channels: [y], params: {signal: rate}, sweep: {gain_y: [1.3, 0.7]}}
  - {id: imu.drift, channels: [x], sweep: {rate_x: [0.15, -0.3]}}
  - {id: imu.drift, channels: [z], sweep: {rate_z: [0.3, -0.15]}}
  - {id: imu.drift, channels: [y], params: {signal: rate}, sweep: {rate_y: [0.1, -0.06]}}
  - {id: imu.transient, channels: [x], sweep: {amplitude_x: [7.0, -13.0], width_s: [0.1, 0.3]}}
  - {id: imu.transient, channels: [z], sweep: {amplitude_z: [13.0, -7.0], width_s: [0.1, 0.3]}}
  - {id: imu.disconnection, channels: [x, y, z]}
  - {id: imu.disconnection, channels: [x]}
  # ---------------------------------------------------------------- air data, magnetometer
  - {id: airspeed.bias, sweep: {bias_mps: [2.0, -3.0, 4.0]}}
  - {id: baro.bias, sweep: {bias_m: [12.0, -25.0]}}
  - {id: mag.bias, channels: [x], sweep: {bias_x: [0.07, -0.13]}}
  - {id: mag.bias, channels: [z], sweep: {bias_z: [0.13, -0.07]}}
  # ---------------------------------------------------------------- servos (single channels)
  - {id: servo.bias, channels: [front_left_aileron], sweep: {bias_deg: [-1.5, 2.5]}}
  - {id: servo.bias, channels: [right_ruddervator], sweep: {bias_deg: [1.5, -2.5]}}
  - {id: servo.bias, channels: [throttle], sweep: {throttle_bias: [-0.08, 0.12]}}
  - {id: servo.stuck, channels: [front_left_aileron]}
  - {id: servo.stuck, channels: [right_ruddervator]}
  - {id: servo.stuck, channels: [throttle]}
  - {id: servo.loose, channels: [front_left_aileron], sweep: {gain: [0.88, 0.93], play_deg: [0.7, 1.3]}}
  - {id: servo.loose, channels: [right_ruddervator], sweep: {gain: [0.88, 0.93], play_deg: [0.7, 1.3]}}
  - {id: servo.damage, channels: [front_left_aileron], sweep: {gain: [0.72, 0.85]}}
  - {id: servo.damage, channels: [right_ruddervator], sweep: {gain: [0.72, 0.85]}}
  - {id: servo.damage, channels: [throttle], sweep: {gain: [0.72, 0.85]}}
  - {id: servo.jitter, channels: [front_left_aileron], sweep: {amplitude_deg: [2.0, 4.0]}}
  - {id: servo.jitter, channels: [right_ruddervator], sweep: {amplitude_deg: [2.0, 4.0]}}
  - {id: servo.jitter, channels: [throttle], sweep: {throttle_amplitude: [0.07, 0.13]}}
