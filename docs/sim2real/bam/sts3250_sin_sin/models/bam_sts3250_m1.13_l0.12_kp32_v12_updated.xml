<mujoco model="bam_sts3250_m1.13_l0.12_kp32_v12">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" meshdir="/work/main/assets/benches" texturedir="/work/main/assets/benches"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <worldbody>
    <body name="arm">
      <joint name="pendulum" solreffriction="0.002" solimpfriction="0.999 0.999" damping="0.0847671" axis="0 1 0"/>
      <geom size="0.005 0.06" pos="0 0 -0.06" type="capsule" contype="0" conaffinity="0" mass="0"/>
      <body name="mass" pos="0 0 -0.12">
        <inertial pos="0 0 0" mass="1.13" diaginertia="1e-07 1e-07 1e-07"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="servo" joint="pendulum" input="pos" biastype="affine" gainprm="57.373" biasprm="0 -57.373 -0.799625"/>
    <general name="back_emf" joint="pendulum" input="vel" biastype="affine" gainprm="0.622328" biasprm="0 0 -0.622328"/>
  </actuator>

  <custom>
    <numeric name="sim2real_friction:pendulum" size="3" data="0.45097 0.249746 0"/>
  </custom>
</mujoco>
