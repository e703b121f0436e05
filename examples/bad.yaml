# Deliberately invalid (used by the tests): faults[2].params.gain_x is above the catalog's maximum 3.0.
name: bad
mission: short
faults:
  - id: gps.spoofing
  - id: imu.bias
  - id: imu.multiplicative
    params:
      gain_x: 5.0
