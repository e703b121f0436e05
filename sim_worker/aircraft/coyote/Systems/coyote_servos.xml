<?xml version="1.0"?>
<!-- Coyote servos: one channel per surface. Each servo command = its own radian command
     (written by the run engine) + the JSBSim normalized commands (driven by JSBSim trim) times the
     maximum deflection, mixed as: front-left = +aileron, front-right = -aileron,
     left ruddervator = elevator + pitch-trim + rudder, right ruddervator = elevator + pitch-trim - rudder.
     Angles in rad, trailing edge down positive. Servo: first-order lag tau = 0.04 s (lag = 1/tau = 25),
     rate limit 300 deg/s (5.236 rad/s), travel +-25 deg (0.436 rad). Throttle: lag tau = 0.1 s. -->
<system name="coyote-servos">
  <!-- servo-bypass = 1 makes every position follow its command instantly (used only while JSBSim trims:
       its iterations run the FCS one frame at a time, which a lagged servo cannot follow) -->
  <property value="0.0">fcs/servo-bypass</property>
  <!-- surface servo lag 1/tau (1/s); a property so a fitted variant (sim_worker/flights/fit.py) can set it -->
  <property value="25.0">fcs/servo-lag-per-s</property>
  <property value="0.0">fcs/front-left-aileron-cmd-rad</property>
  <property value="0.0">fcs/front-right-aileron-cmd-rad</property>
  <property value="0.0">fcs/left-ruddervator-cmd-rad</property>
  <property value="0.0">fcs/right-ruddervator-cmd-rad</property>
  <channel name="servos">
    <fcs_function name="fcs/front-left-aileron-mix-rad">
      <function>
        <sum>
          <property>fcs/front-left-aileron-cmd-rad</property>
            <product><value>0.436332</value><property>fcs/aileron-cmd-norm</property></product>
        </sum>
      </function>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
    </fcs_function>
    <actuator name="fcs/front-left-aileron-servo">
      <input>fcs/front-left-aileron-mix-rad</input>
      <lag>fcs/servo-lag-per-s</lag>
      <rate_limit>5.236</rate_limit>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
      <output>fcs/front-left-aileron-act-rad</output>
    </actuator>
    <switch name="fcs/front-left-aileron-pos-rad">
      <default value="fcs/front-left-aileron-act-rad"/>
      <test logic="AND" value="fcs/front-left-aileron-mix-rad"> fcs/servo-bypass GT 0.5 </test>
    </switch>
    <fcs_function name="fcs/front-right-aileron-mix-rad">
      <function>
        <sum>
          <property>fcs/front-right-aileron-cmd-rad</property>
            <product><value>-0.436332</value><property>fcs/aileron-cmd-norm</property></product>
        </sum>
      </function>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
    </fcs_function>
    <actuator name="fcs/front-right-aileron-servo">
      <input>fcs/front-right-aileron-mix-rad</input>
      <lag>fcs/servo-lag-per-s</lag>
      <rate_limit>5.236</rate_limit>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
      <output>fcs/front-right-aileron-act-rad</output>
    </actuator>
    <switch name="fcs/front-right-aileron-pos-rad">
      <default value="fcs/front-right-aileron-act-rad"/>
      <test logic="AND" value="fcs/front-right-aileron-mix-rad"> fcs/servo-bypass GT 0.5 </test>
    </switch>
    <fcs_function name="fcs/left-ruddervator-mix-rad">
      <function>
        <sum>
          <property>fcs/left-ruddervator-cmd-rad</property>
            <product><value>0.436332</value><property>fcs/elevator-cmd-norm</property></product>
            <product><value>0.436332</value><property>fcs/pitch-trim-cmd-norm</property></product>
            <product><value>0.436332</value><property>fcs/rudder-cmd-norm</property></product>
        </sum>
      </function>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
    </fcs_function>
    <actuator name="fcs/left-ruddervator-servo">
      <input>fcs/left-ruddervator-mix-rad</input>
      <lag>fcs/servo-lag-per-s</lag>
      <rate_limit>5.236</rate_limit>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
      <output>fcs/left-ruddervator-act-rad</output>
    </actuator>
    <switch name="fcs/left-ruddervator-pos-rad">
      <default value="fcs/left-ruddervator-act-rad"/>
      <test logic="AND" value="fcs/left-ruddervator-mix-rad"> fcs/servo-bypass GT 0.5 </test>
    </switch>
    <fcs_function name="fcs/right-ruddervator-mix-rad">
      <function>
        <sum>
          <property>fcs/right-ruddervator-cmd-rad</property>
            <product><value>0.436332</value><property>fcs/elevator-cmd-norm</property></product>
            <product><value>0.436332</value><property>fcs/pitch-trim-cmd-norm</property></product>
            <product><value>-0.436332</value><property>fcs/rudder-cmd-norm</property></product>
        </sum>
      </function>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
    </fcs_function>
    <actuator name="fcs/right-ruddervator-servo">
      <input>fcs/right-ruddervator-mix-rad</input>
      <lag>fcs/servo-lag-per-s</lag>
      <rate_limit>5.236</rate_limit>
      <clipto><min>-0.436332</min><max>0.436332</max></clipto>
      <output>fcs/right-ruddervator-act-rad</output>
    </actuator>
    <switch name="fcs/right-ruddervator-pos-rad">
      <default value="fcs/right-ruddervator-act-rad"/>
      <test logic="AND" value="fcs/right-ruddervator-mix-rad"> fcs/servo-bypass GT 0.5 </test>
    </switch>
    <actuator name="fcs/throttle-servo">
      <input>fcs/throttle-cmd-norm</input>
      <lag>10.0</lag>
      <clipto><min>0.0</min><max>1.0</max></clipto>
      <output>fcs/throttle-act-norm</output>
    </actuator>
    <switch name="fcs/throttle-servo-norm">
      <default value="fcs/throttle-act-norm"/>
      <test logic="AND" value="fcs/throttle-cmd-norm"> fcs/servo-bypass GT 0.5 </test>
    </switch>
  </channel>
  <channel name="effective-deflections">
    <!-- aero inputs from the ACTUAL positions -->
    <fcs_function name="fcs/aileron-eff-rad">
      <function>
        <product>
          <value>0.5</value>
          <difference><property>fcs/front-left-aileron-pos-rad</property><property>fcs/front-right-aileron-pos-rad</property></difference>
        </product>
      </function>
    </fcs_function>
    <fcs_function name="fcs/flap-eff-rad">
      <function>
        <product>
          <value>0.5</value>
          <sum><property>fcs/front-left-aileron-pos-rad</property><property>fcs/front-right-aileron-pos-rad</property></sum>
        </product>
      </function>
    </fcs_function>
    <fcs_function name="fcs/elevator-eff-rad">
      <function>
        <product>
          <value>0.5</value>
          <sum><property>fcs/left-ruddervator-pos-rad</property><property>fcs/right-ruddervator-pos-rad</property></sum>
        </product>
      </function>
    </fcs_function>
    <fcs_function name="fcs/rudder-eff-rad">
      <function>
        <product>
          <value>0.5</value>
          <difference><property>fcs/left-ruddervator-pos-rad</property><property>fcs/right-ruddervator-pos-rad</property></difference>
        </product>
      </function>
    </fcs_function>
  </channel>
</system>
