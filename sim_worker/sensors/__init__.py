"""Sensor models (SPEC §4): IMU, GPS, airspeed, baro, magnetometer."""
