<mujoco model="bam_sts3250_m1.13_l0.12_kp32_v12">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" meshdir="/work/main/assets/benches" texturedir="/work/main/assets/benches"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <worldbody>
    <body name="arm">
      <joint name="pendulum" axis="0 1 0"/>
      <geom size="0.005 0.06" pos="0 0 -0.06" type="capsule" contype="0" conaffinity="0" mass="0"/>
      <body name="mass" pos="0 0 -0.12">
        <inertial pos="0 0 0" mass="1.13" diaginertia="1e-07 1e-07 1e-07"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="servo" joint="pendulum" input="pos" biastype="affine" gainprm="56.7945" biasprm="0 -56.7945 -0.820805"/>
    <general name="back_emf" joint="pendulum" input="vel" biastype="affine" gainprm="0.622328" biasprm="0 0 -0.622328"/>
  </actuator>
</mujoco>
