# A Pixhawk-class board in HIL over USB serial (PX4 with SYS_HITL=1), paced in real time.
name: pixhawk
description: PX4 flight controller, hardware in the loop over USB
link:
  protocol: px4
  endpoint: serial:/dev/ttyACM0:921600
  link_timeout_s: 0.5
  connect_timeout_s: 60
  channel_map:          # PX4 HIL_ACTUATOR_CONTROLS outputs of a custom airframe mixer (adapt to yours)
    front_left_aileron: {index: 0, full_scale_rad: 0.436}
    front_right_aileron: {index: 1, full_scale_rad: 0.436, reversed: true}
    left_ruddervator: {index: 5, full_scale_rad: 0.436}
    right_ruddervator: {index: 6, full_scale_rad: 0.436}
    throttle: {index: 4}
execution:
  fdm_rate_hz: 500
  fc_rate_hz: 250
  record_rate_hz: 50
  pacing: realtime
mavlink_out: [udp:127.0.0.1:14550]
