<?xml version="1.0"?>
<!-- Coyote battery: Li-ion 6S pack, 100 Wh usable (about 23 min level at 25 m/s, 258 W). Electrical power = shaft power (no regeneration when windmilling) / motor+ESC efficiency (0.85)
     + 12 W avionics. State of charge integrated from the power. The motor is cut (throttle-pos-norm = 0)
     when the pack is empty. -->
<system name="coyote-battery">
  <property value="100.0">systems/battery/capacity-wh</property>
  <property value="0.85">systems/battery/motor-efficiency</property>
  <property value="12.0">systems/battery/avionics-w</property>
  <channel name="battery">
    <fcs_function name="systems/battery/power-w">
      <function>
        <sum>
          <property>systems/battery/avionics-w</property>
          <quotient>
            <max>
              <value>0.0</value>
              <product><value>745.69987</value><property>propulsion/engine[0]/power-hp</property></product>
            </max>
            <property>systems/battery/motor-efficiency</property>
          </quotient>
        </sum>
      </function>
    </fcs_function>
    <!-- The motor's power output on the very first frame after initialisation is not defined (JSBSim's
         brushless motor computes it only after the systems ran; open_exec zeroes it), so integration
         starts on the second frame. A selection, not a product with the frame test: 0 x inf is NaN, and a
         NaN here would stay in the integrator for the whole run. -->
    <fcs_function name="systems/battery/power-integrand-w">
      <function>
        <ifthen>
          <gt><property>simulation/frame</property><value>0</value></gt>
          <property>systems/battery/power-w</property>
          <value>0.0</value>
        </ifthen>
      </function>
    </fcs_function>
    <integrator name="systems/battery/energy-used-wh">
      <input>systems/battery/power-integrand-w</input>
      <c1>0.000277777777778</c1>
    </integrator>
    <fcs_function name="systems/battery/soc-norm">
      <function>
        <difference>
          <value>1.0</value>
          <quotient><property>systems/battery/energy-used-wh</property><property>systems/battery/capacity-wh</property></quotient>
        </difference>
      </function>
      <clipto><min>0.0</min><max>1.0</max></clipto>
    </fcs_function>
    <fcs_function name="fcs/throttle-pos-norm">
      <function>
        <product>
          <property>fcs/throttle-servo-norm</property>
          <gt><property>systems/battery/soc-norm</property><value>0.0</value></gt>
        </product>
      </function>
    </fcs_function>
  </channel>
</system>
