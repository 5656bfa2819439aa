<mujoco model="bam_xl330_m0.49_l0.1_kp400_v7.4">
  <!-- nominal pendulum bench written by helom.sim2real.benches; q = 0 hangs down -->
  <compiler angle="radian" meshdir="/work/main/assets/benches" texturedir="/work/main/assets/benches"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <worldbody>
    <body name="arm">
      <joint name="pendulum" solreffriction="0.002" solimpfriction="0.999 0.999" axis="0 1 0"/>
      <geom size="0.005 0.05" pos="0 0 -0.05" type="capsule" contype="0" conaffinity="0" mass="0"/>
      <body name="mass" pos="0 0 -0.1">
        <inertial pos="0 0 0" mass="0.49" diaginertia="1e-07 1e-07 1e-07"/>
      </body>
    </body>
    <body name="pendulum_rotor">
      <inertial pos="1e-09 1e-09 1e-09" mass="1e-13" diaginertia="1e-13 1e-13 1e-13"/>
      <joint name="pendulum_rotor" armature="0.00147003" axis="0 1 0"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="pendulum_transmission" stiffness="101.771" springlength="-0.0025 0.0025">
      <joint joint="pendulum" coef="1"/>
      <joint joint="pendulum_rotor" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="servo" joint="pendulum_rotor" input="pos" biastype="affine" gainprm="0.832016" biasprm="0 -0.832016"/>
    <general name="back_emf" joint="pendulum_rotor" input="vel" biastype="affine" gainprm="0.04821" biasprm="0 0 -0.04821"/>
  </actuator>

  <custom>
    <numeric name="sim2real_friction:pendulum" size="3" data="0 1 0.3"/>
  </custom>
</mujoco>
