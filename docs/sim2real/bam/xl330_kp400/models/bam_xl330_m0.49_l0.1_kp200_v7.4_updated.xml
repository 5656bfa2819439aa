<mujoco model="bam_xl330_m0.49_l0.1_kp200_v7.4">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" meshdir="/work/main/assets/benches" texturedir="/work/main/assets/benches"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <worldbody>
    <body name="arm">
      <joint name="pendulum" solreffriction="0.002" solimpfriction="0.999 0.999" armature="0.00173696" frictionloss="0.0168987" axis="0 1 0"/>
      <geom size="0.005 0.05" pos="0 0 -0.05" type="capsule" contype="0" conaffinity="0" mass="0"/>
      <body name="mass" pos="0 0 -0.1">
        <inertial pos="0 0 0" mass="0.49" diaginertia="1e-07 1e-07 1e-07"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="servo" joint="pendulum" input="pos" biastype="affine" gainprm="0.361233" biasprm="0 -0.361233"/>
    <general name="back_emf" joint="pendulum" input="vel" biastype="affine" gainprm="0.04821" biasprm="0 0 -0.04821"/>
  </actuator>
</mujoco>
