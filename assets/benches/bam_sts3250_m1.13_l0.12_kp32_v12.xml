<!-- sts3250: kp_firmware 32, Vin 12 V -> kp 25.554 Nm/rad, kv 0.62233 Nm s/rad back-EMF (mapping in helom/sim2real/benches.py) -->
<mujoco model="bam_sts3250_m1.13_l0.12_kp32_v12">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <worldbody>
    <body name="arm">
      <joint name="pendulum" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.005" mass="0"
            contype="0" conaffinity="0"/>
      <body name="mass" pos="0 0 -0.12">
        <inertial pos="0 0 0" mass="1.13" diaginertia="1e-7 1e-7 1e-7"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo" joint="pendulum" kp="25.554427" kv="0"/>
    <velocity name="back_emf" joint="pendulum" kv="0.62232766"/>
  </actuator>
</mujoco>
