"""Sensor models (docs/domain.md §4): IMU, GPS, airspeed, baro, magnetometer."""
