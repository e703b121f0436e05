# Shift campaign of the diagnoser (docs/diagnosis.md §5): another day and another mission. Moderate turbulence
# (training: none or light), 8 m/s of wind, the `short` mission (training: `reference`), amplitudes outside
# the training range (about 0.4x or 1.6-2x the references), seed 303.
name: diagnosis-shift
description: Shifted conditions for the diagnoser
mission: short
seed: 303
repetitions: 12
sample: 12
phases: [climb, level, glide]
onset_offset_s: {min: 5.0, max: 25.0}
weather:
  wind_speed_mps: 8.0
  wind_from_deg: {min: 0.0, max: 360.0}
  turbulence: [moderate]
faults:
  - {id: gps.spoofing, channels: [lat, lon], sweep: {lat_offset_deg: [0.09], lon_offset_deg: [-0.02], ramp_s: [0.0, 60.0]}}
  - {id: gps.weak_signal, sweep: {satellites: [9]}}
  - {id: gps.weaker_signal, sweep: {satellites: [3]}}
  - {id: gps.interruption}
  - {id: imu.bias, channels: [x], sweep: {bias_x: [6.0, -1.2]}}
  - {id: imu.bias, channels: [z], sweep: {bias_z: [9.0]}}
  - {id: imu.multiplicative, channels: [x], sweep: {gain_x: [1.55, 0.45]}}
  - {id: imu.drift, channels: [x], sweep: {rate_x: [0.5, -0.1]}}
  - {id: imu.drift, channels: [z], sweep: {rate_z: [0.45]}}
  - {id: imu.transient, channels: [x, y, z], sweep: {amplitude_x: [19.0], amplitude_y: [-4.0], amplitude_z: [17.0], width_s: [0.04, 0.5]}}
  - {id: imu.disconnection}
  - {id: airspeed.bias, sweep: {bias_mps: [6.0, -1.2]}}
  - {id: baro.bias, sweep: {bias_m: [40.0, -8.0]}}
  - {id: mag.bias, channels: [x, y], sweep: {bias_x: [0.2], bias_y: [-0.04]}}
  - {id: servo.bias, channels: [front_left_aileron, right_ruddervator], sweep: {bias_deg: [-4.0, 0.8]}}
  - {id: servo.stuck, channels: [front_right_aileron, throttle]}
  - {id: servo.loose, channels: [front_left_aileron], sweep: {gain: [0.82], play_deg: [2.2]}}
  - {id: servo.damage, channels: [left_ruddervator, right_ruddervator], sweep: {gain: [0.6, 0.93]}}
  - {id: servo.jitter, channels: [front_right_aileron], sweep: {amplitude_deg: [6.0, 1.2]}}
