<!-- xl330: kp_firmware 200, Vin 7.4 V -> kp 0.88577 Nm/rad, kv 0.04821 Nm s/rad back-EMF (mapping in helom/sim2real/benches.py) -->
<mujoco model="bam_xl330_m0.49_l0.1_kp200_v7.4">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <worldbody>
    <body name="arm">
      <joint name="pendulum" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.1" size="0.005" mass="0"
            contype="0" conaffinity="0"/>
      <body name="mass" pos="0 0 -0.1">
        <inertial pos="0 0 0" mass="0.49" diaginertia="1e-7 1e-7 1e-7"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo" joint="pendulum" kp="0.88577189" kv="0"/>
    <velocity name="back_emf" joint="pendulum" kv="0.048210041"/>
  </actuator>
</mujoco>
