# Test campaign of the diagnoser (docs/diagnosis.md §5): nothing here occurs in examples/diagnosis-train.yaml.
#   seed 202 (training 101); onsets 21-40 s into the phase (training 2-20 s); winds from 180-360 deg
#   (training 0-180 deg); channels/axes the training never faults (other servos, axis pairs, lat or lon
#   alone, ...); amplitudes between 0.5x and 1.5x the reference injections, off the training grid.
# 30 repetitions (30 fault-free baselines of about 5 minutes: 2.6 flight hours for the false-alarm count),
# each flying 14 of the combinations below.
name: diagnosis-test
description: Held-out test runs for the diagnoser
mission: reference
seed: 202
repetitions: 30
sample: 14
phases: [climb, level, glide]
onset_offset_s: {min: 21.0, max: 40.0}
weather:
  wind_speed_mps: {min: 0.5, max: 5.5}
  wind_from_deg: {min: 180.0, max: 360.0}
  turbulence: [none, light]
faults:
  # ---------------------------------------------------------------- GPS
  - {id: gps.spoofing, channels: [lat], sweep: {lat_offset_deg: [0.045, -0.07], ramp_s: [0.0, 150.0]}}
  - {id: gps.spoofing, channels: [lon], sweep: {lon_offset_deg: [-0.035, 0.065], ramp_s: [0.0, 150.0]}}
  - {id: gps.weak_signal, sweep: {satellites: [11, 13]}}
  - {id: gps.weaker_signal, sweep: {satellites: [5, 7]}}
  - {id: gps.interruption, duration_s: 15.0}
  - {id: gps.interruption, duration_s: 60.0}
  # ---------------------------------------------------------------- IMU (axis combinations)
  - {id: imu.bias, channels: [x, z], sweep: {bias_x: [2.5, -4.3], bias_z: [3.7]}}
  - {id: imu.bias, channels: [y], sweep: {bias_y: [1.8, -3.2]}}
  - {id: imu.bias, channels: [x, z], params: {signal: rate}, sweep: {bias_x: [1.2], bias_z: [-2.0, 2.8]}}
  - {id: imu.multiplicative, channels: [x, z], sweep: {gain_x: [1.25], gain_z: [1.12, 1.42]}}
  - {id: imu.multiplicative, channels: [y], sweep: {gain_y: [1.2, 1.4]}}
  - {id: imu.multiplicative, channels: [x, z], params: {signal: rate}, sweep: {gain_x: [1.25], gain_z: [0.75]}}
  - {id: imu.drift, channels: [x, z], sweep: {rate_x: [0.22, -0.13], rate_z: [0.37]}}
  - {id: imu.drift, channels: [y], sweep: {rate_y: [0.2, -0.32]}}
  - {id: imu.drift, channels: [x, z], params: {signal: rate}, sweep: {rate_x: [0.08], rate_z: [-0.05]}}
  - {id: imu.transient, channels: [x, y], sweep: {amplitude_x: [5.5, -11.0], amplitude_y: [14.5], width_s: [0.06, 0.2]}}
  - {id: imu.transient, channels: [y, z], sweep: {amplitude_y: [-8.0], amplitude_z: [11.0], width_s: [0.15]}}
  - {id: imu.disconnection, channels: [y]}
  - {id: imu.disconnection, channels: [x, z]}
  # ---------------------------------------------------------------- air data, magnetometer
  - {id: airspeed.bias, sweep: {bias_mps: [1.6, -2.5, 3.5, -4.4]}}
  - {id: baro.bias, sweep: {bias_m: [10.5, -18.0, 29.0]}}
  - {id: mag.bias, channels: [y], sweep: {bias_y: [0.1, -0.06]}}
  - {id: mag.bias, channels: [x, y, z], sweep: {bias_x: [0.09], bias_y: [-0.12], bias_z: [0.05]}}
  # ---------------------------------------------------------------- servos (other channels, combinations)
  - {id: servo.bias, channels: [front_right_aileron], sweep: {bias_deg: [-2.8, 1.2]}}
  - {id: servo.bias, channels: [front_left_aileron, front_right_aileron, left_ruddervator, right_ruddervator], sweep: {bias_deg: [-2.2]}}
  - {id: servo.bias, channels: [throttle], sweep: {throttle_bias: [-0.13, 0.06]}}
  - {id: servo.stuck, channels: [left_ruddervator]}
  - {id: servo.stuck, channels: [front_right_aileron]}
  - {id: servo.stuck, channels: [front_left_aileron, front_right_aileron, left_ruddervator, right_ruddervator]}
  - {id: servo.loose, channels: [left_ruddervator], sweep: {gain: [0.86, 0.91], play_deg: [0.6, 1.45]}}
  - {id: servo.loose, channels: [front_right_aileron], sweep: {gain: [0.95], play_deg: [1.1]}}
  - {id: servo.damage, channels: [left_ruddervator], sweep: {gain: [0.75, 0.88]}}
  - {id: servo.damage, channels: [front_right_aileron], sweep: {gain: [0.78]}}
  - {id: servo.damage, channels: [front_left_aileron, front_right_aileron, left_ruddervator, right_ruddervator], sweep: {gain: [0.8]}}
  - {id: servo.jitter, channels: [left_ruddervator], sweep: {amplitude_deg: [1.6, 3.2]}}
  - {id: servo.jitter, channels: [front_right_aileron], sweep: {amplitude_deg: [4.4]}}
  - {id: servo.jitter, channels: [throttle], sweep: {throttle_amplitude: [0.1]}}
