<mujoco model="hebi_x5_1_unloaded">
  <!-- nominal unloaded HEBI X5-1 output written by helom.sim2real.benches: ideal servo,
       kp 15 Nm/rad (HEBI Daisy position gain), velocity kv 0.125 Nm s/rad
       (HEBI velocity gain 0.05 PWM per rad/s x 2.5 Nm peak),
       output inertia 0.0005 kg m^2 (assumed). Gravity off: the axis is not loaded. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="output">
      <joint name="output" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="0.0005 0.0005 0.0005"/>
    </body>
  </worldbody>
  <actuator>
    <position name="position" joint="output" kp="15" kv="0"/>
    <velocity name="velocity" joint="output" kv="0.125"/>
  </actuator>
</mujoco>
