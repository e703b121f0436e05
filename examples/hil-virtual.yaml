# A bench without hardware: the worker is the PX4-style simulator on TCP 4560 and `uavsim fcc` (the built-in
# flight computer in its own process) is the flight computer under test, in lockstep.
#   uavsim hil campaign examples/smoke.yaml --bench examples/hil-virtual.yaml --spawn-fcc --out data/hil-smoke
# or start the flight computer yourself (another machine works too):
#   uavsim fcc --connect tcp:WORKER:4560
name: virtual
description: built-in flight computer in a separate process over the PX4 simulator MAVLink API
link:
  protocol: px4
  endpoint: tcp:0.0.0.0:4560
  link_timeout_s: 0.5
  connect_timeout_s: 30
  # channel_map: the default (controls 0..3 = front left/right aileron, left/right ruddervator, 4 = throttle)
execution:
  fdm_rate_hz: 250      # HIL_SENSOR goes out once per flight-computer tick: 250 Hz
  fc_rate_hz: 250
  record_rate_hz: 50
  pacing: fast          # lockstep: as fast as the flight computer answers
mavlink_out: [udp:127.0.0.1:14550]   # QGroundControl / Mission Planner / MAVProxy
mavlink_out_bind: udp:0.0.0.0:14551
tlog: true
