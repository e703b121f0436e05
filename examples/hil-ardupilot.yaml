# ArduPlane SITL as the bench's flight computer through its JSON physics interface (docs/hil.md §2).
# The bench starts `arduplane` (on PATH) for every run with --home = the run's launch point, waits for it on
# SERIAL0 (TCP 5760), uploads the run's mission, sets AUTO, arms, and launches it from the tube:
#   uavsim hil campaign examples/smoke.yaml --bench examples/hil-ardupilot.yaml --out data/hil-arduplane
# Watch it with a ground station on SITL's SERIAL1: mavproxy.py --master tcp:127.0.0.1:5762
name: arduplane
description: ArduPlane SITL (JSON physics backend on UDP 9002), started by the bench for every run
link:
  protocol: ardupilot_json
  endpoint: udp:0.0.0.0:9002
  link_timeout_s: 3        # above ArduPilot's 1.1 s resend period: a lost datagram is answered, not a lost link
  connect_timeout_s: 60
  ardupilot:
    mavlink: tcp:127.0.0.1:5760   # SERIAL0: SITL sends no frame before this connection (tcp:0:wait)
    restart: supervisor           # a fresh SITL per run; `reboot` sends MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN instead
    command: [arduplane, --model, "JSON:{json_host}", --home, "{home}", -w, --defaults, "{defaults}",
              --sim-port-out, "{json_port}", --base-port, "{mavlink_port}"]
    defaults: [ardupilot/coyote.parm]  # relative to this file
    workdir: data/sitl            # SITL's working directory (eeprom, logs), relative to where the bench runs
    sitl_log: data/sitl/arduplane.log
    bench_does: [wait_ready, mission, mode, arm]   # drop steps to do them by hand in a ground station
    stroke_accel_mps2: 100        # the tube's push, above coyote.parm's TKOFF_THR_MINACC 15
  channel_map:          # SERVO1..5 of coyote.parm (0-based here), PWM 1000..1500..2000
    front_left_aileron: {index: 0, full_scale_rad: 0.436}
    front_right_aileron: {index: 1, full_scale_rad: 0.436}
    left_ruddervator: {index: 2, full_scale_rad: 0.436}
    right_ruddervator: {index: 3, full_scale_rad: 0.436}
    throttle: {index: 4}
execution:
  fdm_rate_hz: 250
  fc_rate_hz: 250       # = coyote.parm's SIM_RATE_HZ 250
  record_rate_hz: 50
  pacing: fast          # ArduPilot's JSON backend is lockstep
mavlink_out: []         # ArduPilot serves its own MAVLink (SERIAL1, TCP 5762)
