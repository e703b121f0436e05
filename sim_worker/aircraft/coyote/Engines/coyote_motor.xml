<?xml version="1.0"?>
<!-- Coyote-like UAV: brushless DC outrunner on a 6S pack (22.2 V), JSBSim FGBrushLessDCMotor.
     (JSBSim's plain <electric_engine> computes torque = power / omega, which diverges from a stopped
     propeller and makes JSBSim's trim fail; the brushless model has a finite stall torque.)
     Kv 420 rpm/V -> no-load 9324 rpm; coil resistance 0.25 ohm (winding + ESC current limit) gives a
     stall torque of about 2 N m, i.e. about 1.2 kW shaft at the full-throttle operating point with
     the 0.36 m propeller near 40 m/s (docs/aircraft.md, propulsion). -->
<brushless_dc_motor name="coyote_motor">
  <maxvolts> 22.2 </maxvolts>
  <velocityconstant> 560 </velocityconstant>
  <coilresistance> 0.10 </coilresistance>
  <noloadcurrent> 1.0 </noloadcurrent>
  <deceleration_factor> 1.0 </deceleration_factor>
</brushless_dc_motor>
