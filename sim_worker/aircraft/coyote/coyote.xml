<?xml version="1.0"?>
<!--
  Coyote-like tube-launched UAV: tandem wing (front high, rear low), upright V-tail with two ruddervators,
  electric pusher propeller. Every number is derived in docs/aircraft.md.
  Structural frame: x aft from the nose, y right, z up (metres).
  Servo and battery systems: Systems/coyote_servos.xml, Systems/coyote_battery.xml.
-->
<fdm_config name="coyote" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author>uavsim</author>
    <description>Coyote-like tandem-wing V-tail electric UAV, 9 kg</description>
    <note>Reference area = total wing area 0.335 m2, span 1.67 m, chord 0.21 m. Estimates: docs/aircraft.md</note>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.335 </wingarea>
    <wingspan unit="M"> 1.67 </wingspan>
    <chord unit="M"> 0.21 </chord>
    <htailarea unit="M2"> 0.135 </htailarea>
    <htailarm unit="M"> 0.381 </htailarm>
    <vtailarea unit="M2"> 0.06 </vtailarea>
    <vtailarm unit="M"> 0.451 </vtailarm>
    <!-- aero reference point at the CG: all static margin effects are explicit in the Cm function -->
    <location name="AERORP" unit="M"> <x> 0.479 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.10 </x> <y> 0.0 </y> <z> -0.03 </z> </location>
    <location name="VRP" unit="M"> <x> 0.479 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <!-- constant mass 9 kg (6.5 kg empty incl. battery/servos/parachute + 2.5 kg payload), x-z symmetric -->
    <ixx unit="KG*M2"> 0.214 </ixx>
    <iyy unit="KG*M2"> 0.519 </iyy>
    <izz unit="KG*M2"> 0.719 </izz>
    <ixy unit="KG*M2"> 0.0 </ixy>
    <ixz unit="KG*M2"> 0.0 </ixz>
    <iyz unit="KG*M2"> 0.0 </iyz>
    <emptywt unit="KG"> 9.0 </emptywt>
    <location name="CG" unit="M"> <x> 0.479 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- belly skids and wing tips: only for resting on / striking the ground (parachute recovery) -->
    <contact type="STRUCTURE" name="NOSE_SKID">
      <location unit="M"> <x> 0.05 </x> <y> 0.0 </y> <z> -0.07 </z> </location>
      <static_friction> 0.5 </static_friction>
      <dynamic_friction> 0.4 </dynamic_friction>
      <spring_coeff unit="N/M"> 15000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 250 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="TAIL_SKID">
      <location unit="M"> <x> 0.98 </x> <y> 0.0 </y> <z> -0.07 </z> </location>
      <static_friction> 0.5 </static_friction>
      <dynamic_friction> 0.4 </dynamic_friction>
      <spring_coeff unit="N/M"> 15000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 250 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_WING_TIP">
      <location unit="M"> <x> 0.30 </x> <y> -0.835 </y> <z> 0.06 </z> </location>
      <static_friction> 0.5 </static_friction>
      <dynamic_friction> 0.4 </dynamic_friction>
      <spring_coeff unit="N/M"> 8000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 150 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WING_TIP">
      <location unit="M"> <x> 0.30 </x> <y> 0.835 </y> <z> 0.06 </z> </location>
      <static_friction> 0.5 </static_friction>
      <dynamic_friction> 0.4 </dynamic_friction>
      <spring_coeff unit="N/M"> 8000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 150 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <!-- electric motor in the tail cone driving a pusher propeller behind the body -->
    <!-- motor at x = 0.97 m (its mass is in mass_balance; JSBSim uses only the thruster location) -->
    <engine file="coyote_motor">
      <thruster file="coyote_prop">
        <sense> 1 </sense>
        <location unit="M"> <x> 1.03 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
      </thruster>
    </engine>
  </propulsion>

  <system file="coyote_servos"/>
  <system file="coyote_battery"/>

  <aerodynamics>

    <!-- multiplicative scales on named coefficients (1.0 = the documented estimates, docs/aircraft.md);
         a fitted variant (sim_worker/flights/fit.py) sets them before the trim. x * 1.0 is exact, so the
         default model is unchanged bit for bit. -->
    <property value="1.0">aero/scale/lift-slope</property>
    <property value="1.0">aero/scale/pitch-damping</property>
    <property value="1.0">aero/scale/elevator-power</property>
    <property value="1.0">aero/scale/aileron-power</property>

    <!-- basic (untrimmed, zero-deflection) lift coefficient of the tandem pair + body, with stall -->
    <function name="aero/function/CL-basic">
      <description>CL(alpha): CL0 0.08, CLalpha 5.00/rad, front-wing stall 12-14 deg, CLmax 1.10</description>
      <table>
        <independentVar lookup="row">aero/alpha-deg</independentVar>
        <tableData>
          -90  0.00
          -60 -0.68
          -45 -0.85
          -30 -0.72
          -20 -0.70
          -16 -0.78
          -14 -0.86
          -12 -0.84
          -10 -0.76
           -8 -0.618
            8  0.778
           10  0.950
           11  1.020
           12  1.070
           13  1.100
           14  1.080
           15  1.000
           16  0.900
           18  0.820
           20  0.800
           25  0.820
           30  0.850
           45  0.880
           60  0.700
           90  0.000
        </tableData>
      </table>
    </function>

    <axis name="LIFT">
      <function name="aero/force/lift">
        <description>qS (CLbasic + CLq qhat + CLadot adothat + CLde de + CLdf df)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product><property>aero/function/CL-basic</property><property>aero/scale/lift-slope</property></product>
            <product><value>3.42</value><property>aero/ci2vel</property><property>velocities/q-aero-rad_sec</property></product>
            <product><value>1.81</value><property>aero/ci2vel</property><property>aero/alphadot-rad_sec</property></product>
            <product><value>0.257</value><property>fcs/elevator-eff-rad</property></product>
            <product><value>0.593</value><property>fcs/flap-eff-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag">
        <description>qS (CD0 + k CL^2 + CDstall(alpha) + CDbeta beta^2)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <value>0.028</value>
            <product><value>0.0531</value><property>aero/function/CL-basic</property><property>aero/function/CL-basic</property></product>
            <product><value>0.20</value><property>aero/beta-rad</property><property>aero/beta-rad</property></product>
            <table>
              <independentVar lookup="row">aero/alpha-deg</independentVar>
              <tableData>
                -90  1.20
                -60  1.00
                -45  0.75
                -30  0.40
                -20  0.16
                -16  0.07
                -14  0.03
                -12  0.01
                -10  0.00
                 10  0.00
                 12  0.01
                 14  0.03
                 16  0.07
                 20  0.16
                 30  0.40
                 45  0.75
                 60  1.00
                 90  1.20
              </tableData>
            </table>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <description>qS (CYb beta + CYp phat + CYr rhat + CYdr dr)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product><value>-0.31</value><property>aero/beta-rad</property></product>
            <product><value>-0.027</value><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>0.136</value><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>0.216</value><property>fcs/rudder-eff-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description>qSb (Clb beta + Clp phat + CL/4 rhat + Clda da + Cldr dr)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product><value>-0.10</value><property>aero/beta-rad</property></product>
            <product><value>-0.75</value><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>0.25</value><property>aero/function/CL-basic</property><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>0.22</value><property>fcs/aileron-eff-rad</property><property>aero/scale/aileron-power</property></product>
            <product><value>0.020</value><property>fcs/rudder-eff-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <description>qSc (Cm0 - SM CLbasic + Cmq qhat + Cmadot adothat + Cmde de + Cmdf df + Cmstall(alpha)), about the CG</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <value>0.055</value>
            <product><value>-0.12</value><property>aero/function/CL-basic</property></product>
            <product><value>-20.9</value><property>aero/ci2vel</property><property>velocities/q-aero-rad_sec</property><property>aero/scale/pitch-damping</property></product>
            <product><value>-3.29</value><property>aero/ci2vel</property><property>aero/alphadot-rad_sec</property></product>
            <product><value>-0.553</value><property>fcs/elevator-eff-rad</property><property>aero/scale/elevator-power</property></product>
            <product><value>0.635</value><property>fcs/flap-eff-rad</property></product>
            <table>
              <independentVar lookup="row">aero/alpha-deg</independentVar>
              <tableData>
                -90  0.40
                -30  0.25
                -18  0.15
                -14  0.05
                -12  0.00
                 11  0.00
                 13 -0.03
                 15 -0.10
                 18 -0.18
                 25 -0.25
                 45 -0.35
                 90 -0.45
              </tableData>
            </table>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description>qSb (Cnb beta - CL/8 phat + Cnr rhat + Cndr dr + Cnda da)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product><value>0.050</value><property>aero/beta-rad</property></product>
            <product><value>-0.125</value><property>aero/function/CL-basic</property><property>aero/bi2vel</property><property>velocities/p-aero-rad_sec</property></product>
            <product><value>-0.050</value><property>aero/bi2vel</property><property>velocities/r-aero-rad_sec</property></product>
            <product><value>-0.058</value><property>fcs/rudder-eff-rad</property></product>
            <product><value>-0.012</value><property>fcs/aileron-eff-rad</property></product>
          </sum>
        </product>
      </function>
    </axis>

  </aerodynamics>

</fdm_config>
