<?xml version="1.0"?>
<!--
  Aerosonde small UAV for JSBSim, shipped with ppcrl (src/ppcrl/plants/aircraft/aerosonde).

  Every number is transcribed from R. W. Beard and T. W. McLain, "Small Unmanned Aircraft:
  Theory and Practice", Princeton University Press, 2012: Appendix E, Tables E.1 (mass,
  inertia, geometry, propulsion) and E.2 (aerodynamic coefficients), with the models of
  chapter 4: lift blended into a flat-plate model past the stall angle (eq. 4.9–4.10,
  M = 50, α0 = 0.4712 rad), parabolic drag C_D(α) = C_Dp + (C_L0 + C_Lα α)² / (π e AR)
  (eq. 4.11, e = 0.9), linear side force and moments, and the propeller force
  F = ½ ρ S_prop C_prop ((k_motor δt)² − V²) (eq. 4.18; S_prop = 0.2027 m², C_prop = 1,
  k_motor = 80 m/s, the motor torque k_Tp = 0). The lift and drag tables are those
  formulas evaluated every 0.05 rad of α (ppcrl writes them; nothing here comes from
  another project's aircraft file). The book's sign convention for the surfaces is kept:
  positive elevator pitches the nose down (C_mδe < 0), positive aileron rolls right
  (C_lδa > 0), positive rudder yaws left (C_nδr < 0). The surfaces take their commands
  at once (no servo lag), within ±25°; the throttle within [0, 1].
-->
<fdm_config name="aerosonde" version="2.0" release="BETA"
    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author>ppcrl</author>
    <description>Aerosonde small UAV (Beard and McLain 2012, Appendix E)</description>
    <reference refID="BM2012" author="R. W. Beard, T. W. McLain"
        title="Small Unmanned Aircraft: Theory and Practice" date="2012"/>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>
    <wingspan unit="M"> 2.8956 </wingspan>
    <chord unit="M"> 0.18994 </chord>
    <htailarea unit="M2"> 0.0 </htailarea>
    <htailarm unit="M"> 0.0 </htailarm>
    <vtailarea unit="M2"> 0.0 </vtailarea>
    <vtailarm unit="M"> 0.0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.8244 </ixx>
    <iyy unit="KG*M2"> 1.135 </iyy>
    <izz unit="KG*M2"> 1.759 </izz>
    <ixz unit="KG*M2"> 0.1204 </ixz>
    <emptywt unit="KG"> 13.5 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <contact type="STRUCTURE" name="NOSE">
      <location unit="M"> <x> -0.5 </x> <y> 0.0 </y> <z> -0.2 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 500 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 50 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_WING">
      <location unit="M"> <x> 0.1 </x> <y> -1.4 </y> <z> -0.1 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 500 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 50 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WING">
      <location unit="M"> <x> 0.1 </x> <y> 1.4 </y> <z> -0.1 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 500 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 50 </damping_coeff>
    </contact>
  </ground_reactions>

  <external_reactions>
    <!-- the propeller force along the body x axis, eq. 4.18 (its magnitude: fcs/thrust-lbs) -->
    <force name="propeller" frame="BODY" unit="LBS">
      <function>
        <property>fcs/thrust-lbs</property>
      </function>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <direction> <x> 1.0 </x> <y> 0.0 </y> <z> 0.0 </z> </direction>
    </force>
  </external_reactions>

  <flight_control name="ppcrl inner loop interface">
    <property value="0.0">fcs/throttle-cmd</property>
    <property value="0.0">fcs/elevator-cmd-rad</property>
    <property value="0.0">fcs/aileron-cmd-rad</property>
    <property value="0.0">fcs/rudder-cmd-rad</property>
    <channel name="propeller">
      <pure_gain name="fcs/throttle-pos">
        <input>fcs/throttle-cmd</input>
        <gain>1.0</gain>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      </pure_gain>
      <fcs_function name="fcs/thrust-lbs">
        <description>½ ρ S_prop C_prop ((k_motor δt)² − V²), N → lbf</description>
        <function>
          <product>
            <value> 0.224809 </value>
            <value> 0.5 </value>
            <property>atmosphere/rho-slugs_ft3</property>
            <value> 515.379 </value>
            <value> 0.2027 </value>
            <difference>
              <pow> <product> <value> 80.0 </value> <property>fcs/throttle-pos</property> </product> <value> 2.0 </value> </pow>
              <pow> <product> <value> 0.3048 </value> <property>velocities/vt-fps</property> </product> <value> 2.0 </value> </pow>
            </difference>
          </product>
        </function>
      </fcs_function>
    </channel>
    <channel name="surfaces">
      <pure_gain name="fcs/elevator-pos-rad">
        <input>fcs/elevator-cmd-rad</input>
        <gain>1.0</gain>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
      </pure_gain>
      <pure_gain name="fcs/aileron-pos-rad">
        <input>fcs/aileron-cmd-rad</input>
        <gain>1.0</gain>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
      </pure_gain>
      <pure_gain name="fcs/rudder-pos-rad">
        <input>fcs/rudder-cmd-rad</input>
        <gain>1.0</gain>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
      </pure_gain>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="LIFT">
      <function name="aero/force/lift_alpha">
        <description>q S C_L(α), eq. 4.9–4.10</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -0.600  -0.52828
              -0.550  -0.48779
              -0.500  -0.60293
              -0.450  -1.03274
              -0.400  -1.07731
              -0.350  -0.92585
              -0.300  -0.75489
              -0.250  -0.58249
              -0.200  -0.41000
              -0.150  -0.23750
              -0.100  -0.06500
              -0.050   0.10750
               0.000   0.28000
               0.050   0.45250
               0.100   0.62500
               0.150   0.79750
               0.200   0.97000
               0.250   1.14248
               0.300   1.31478
               0.350   1.48455
               0.400   1.62182
               0.450   1.44865
               0.500   0.71020
               0.550   0.49848
               0.600   0.52918
               0.650   0.58339
               0.700   0.63487
               0.750   0.67993
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_de">
        <description>q S C_Lδe δe (C_Lq = 0)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/elevator-pos-rad</property>
          <value>-0.36</value>
        </product>
      </function>
    </axis>
    <axis name="DRAG">
      <function name="aero/force/drag_alpha">
        <description>q S C_D(α), eq. 4.11</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -0.600   0.11804
              -0.550   0.10440
              -0.500   0.09214
              -0.450   0.08127
              -0.400   0.07177
              -0.350   0.06366
              -0.300   0.05692
              -0.250   0.05157
              -0.200   0.04760
              -0.150   0.04501
              -0.100   0.04380
              -0.050   0.04397
               0.000   0.04552
               0.050   0.04845
               0.100   0.05276
               0.150   0.05846
               0.200   0.06553
               0.250   0.07398
               0.300   0.08382
               0.350   0.09503
               0.400   0.10763
               0.450   0.12161
               0.500   0.13697
               0.550   0.15370
               0.600   0.17182
               0.650   0.19132
               0.700   0.21220
               0.750   0.23447
            </tableData>
          </table>
        </product>
      </function>
    </axis>
    <axis name="SIDE">
      <function name="aero/force/side_beta">
        <description>q S C_Yβ β</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/beta-rad</property>
          <value>-0.98</value>
        </product>
      </function>
      <function name="aero/force/side_dr">
        <description>q S C_Yδr δr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/rudder-pos-rad</property>
          <value>-0.17</value>
        </product>
      </function>
    </axis>
    <axis name="ROLL">
      <function name="aero/moment/roll_beta">
        <description>q S b C_lβ β</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property>
          <value>-0.12</value>
        </product>
      </function>
      <function name="aero/moment/roll_p">
        <description>q S b C_lp b p/(2V)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/p-aero-rad_sec</property>
          <value>-0.26</value>
        </product>
      </function>
      <function name="aero/moment/roll_r">
        <description>q S b C_lr b r/(2V)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/r-aero-rad_sec</property>
          <value>0.14</value>
        </product>
      </function>
      <function name="aero/moment/roll_da">
        <description>q S b C_lδa δa</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/aileron-pos-rad</property>
          <value>0.08</value>
        </product>
      </function>
      <function name="aero/moment/roll_dr">
        <description>q S b C_lδr δr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property>
          <value>0.105</value>
        </product>
      </function>
    </axis>
    <axis name="PITCH">
      <function name="aero/moment/pitch_0">
        <description>q S c C_m0</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <value>-0.02338</value>
        </product>
      </function>
      <function name="aero/moment/pitch_alpha">
        <description>q S c C_mα α</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/alpha-rad</property>
          <value>-0.38</value>
        </product>
      </function>
      <function name="aero/moment/pitch_q">
        <description>q S c C_mq c q/(2V)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/ci2vel</property>
          <property>velocities/q-aero-rad_sec</property>
          <value>-3.6</value>
        </product>
      </function>
      <function name="aero/moment/pitch_de">
        <description>q S c C_mδe δe</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>fcs/elevator-pos-rad</property>
          <value>-0.5</value>
        </product>
      </function>
    </axis>
    <axis name="YAW">
      <function name="aero/moment/yaw_beta">
        <description>q S b C_nβ β</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property>
          <value>0.25</value>
        </product>
      </function>
      <function name="aero/moment/yaw_p">
        <description>q S b C_np b p/(2V)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/p-aero-rad_sec</property>
          <value>0.022</value>
        </product>
      </function>
      <function name="aero/moment/yaw_r">
        <description>q S b C_nr b r/(2V)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/r-aero-rad_sec</property>
          <value>-0.35</value>
        </product>
      </function>
      <function name="aero/moment/yaw_da">
        <description>q S b C_nδa δa</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/aileron-pos-rad</property>
          <value>0.06</value>
        </product>
      </function>
      <function name="aero/moment/yaw_dr">
        <description>q S b C_nδr δr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property>
          <value>-0.032</value>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
