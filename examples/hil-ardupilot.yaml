# ArduPlane SITL as the flight computer through its JSON physics interface:
#   sim_vehicle.py -v ArduPlane --model JSON:WORKER_IP --add-param-file=examples/ardupilot/coyote.parm
#   uavsim hil campaign examples/smoke.yaml --bench examples/hil-ardupilot.yaml --out data/hil-ardupilot
name: arduplane
description: ArduPlane SITL (JSON physics backend on UDP 9002)
link:
  protocol: ardupilot_json
  endpoint: udp:0.0.0.0:9002
  link_timeout_s: 0.5
  connect_timeout_s: 120
  ardupilot_mavlink: tcp:127.0.0.1:5762   # SITL's second MAVLink port: SIM_GPS1_* follow the GPS faults
  channel_map:          # SERVO1..5 of coyote.parm (0-based here), PWM 1000..1500..2000
    front_left_aileron: {index: 0, full_scale_rad: 0.436}
    front_right_aileron: {index: 1, full_scale_rad: 0.436}
    left_ruddervator: {index: 2, full_scale_rad: 0.436}
    right_ruddervator: {index: 3, full_scale_rad: 0.436}
    throttle: {index: 4}
execution:
  fdm_rate_hz: 250
  fc_rate_hz: 250       # ArduPilot SIM_RATE_HZ 250
  record_rate_hz: 50
  pacing: fast          # ArduPilot's JSON backend is lockstep
mavlink_out: []         # ArduPilot serves its own MAVLink (5760)
