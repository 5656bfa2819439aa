<!-- Small generic quadruped used only to show that kernels/ is not tied to Daisy.
     Free base, 4 legs x (abduction, hip, knee) hinges, position actuators, foot sites with touch sensors. -->
<mujoco model="test_quadruped">
  <option timestep="0.005"/>
  <default>
    <joint damping="0.1" armature="0.01"/>
    <geom friction="0.8 0.005 0.0001" contype="1" conaffinity="1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="trunk" pos="0 0 0.32">
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.25 0.1 0.05" mass="6"/>
      <body name="fl_hip" pos="0.2 0.1 0">
        <joint name="fl_abd" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 0.05 0" size="0.03" mass="0.5"/>
        <body name="fl_thigh" pos="0 0.05 0">
          <joint name="fl_hip" axis="0 1 0" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.025" mass="0.6"/>
          <body name="fl_calf" pos="0 0 -0.15">
            <joint name="fl_knee" axis="0 1 0" range="-2.5 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.02" mass="0.3"/>
            <geom name="fl_foot" type="sphere" pos="0 0 -0.15" size="0.025" mass="0.05"/>
            <site name="fl_foot" pos="0 0 -0.15" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="fr_hip" pos="0.2 -0.1 0">
        <joint name="fr_abd" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 -0.05 0" size="0.03" mass="0.5"/>
        <body name="fr_thigh" pos="0 -0.05 0">
          <joint name="fr_hip" axis="0 1 0" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.025" mass="0.6"/>
          <body name="fr_calf" pos="0 0 -0.15">
            <joint name="fr_knee" axis="0 1 0" range="-2.5 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.02" mass="0.3"/>
            <geom name="fr_foot" type="sphere" pos="0 0 -0.15" size="0.025" mass="0.05"/>
            <site name="fr_foot" pos="0 0 -0.15" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="rl_hip" pos="-0.2 0.1 0">
        <joint name="rl_abd" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 0.05 0" size="0.03" mass="0.5"/>
        <body name="rl_thigh" pos="0 0.05 0">
          <joint name="rl_hip" axis="0 1 0" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.025" mass="0.6"/>
          <body name="rl_calf" pos="0 0 -0.15">
            <joint name="rl_knee" axis="0 1 0" range="-2.5 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.02" mass="0.3"/>
            <geom name="rl_foot" type="sphere" pos="0 0 -0.15" size="0.025" mass="0.05"/>
            <site name="rl_foot" pos="0 0 -0.15" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="rr_hip" pos="-0.2 -0.1 0">
        <joint name="rr_abd" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 -0.05 0" size="0.03" mass="0.5"/>
        <body name="rr_thigh" pos="0 -0.05 0">
          <joint name="rr_hip" axis="0 1 0" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.025" mass="0.6"/>
          <body name="rr_calf" pos="0 0 -0.15">
            <joint name="rr_knee" axis="0 1 0" range="-2.5 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.15" size="0.02" mass="0.3"/>
            <geom name="rr_foot" type="sphere" pos="0 0 -0.15" size="0.025" mass="0.05"/>
            <site name="rr_foot" pos="0 0 -0.15" size="0.035"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="fl_abd" joint="fl_abd" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="fl_hip" joint="fl_hip" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="fl_knee" joint="fl_knee" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="fr_abd" joint="fr_abd" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="fr_hip" joint="fr_hip" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="fr_knee" joint="fr_knee" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rl_abd" joint="rl_abd" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rl_hip" joint="rl_hip" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rl_knee" joint="rl_knee" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rr_abd" joint="rr_abd" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rr_hip" joint="rr_hip" kp="30" kv="0.8" ctrlrange="-3 3"/>
    <position name="rr_knee" joint="rr_knee" kp="30" kv="0.8" ctrlrange="-3 3"/>
  </actuator>
  <sensor>
    <touch name="fl_touch" site="fl_foot"/>
    <touch name="fr_touch" site="fr_foot"/>
    <touch name="rl_touch" site="rl_foot"/>
    <touch name="rr_touch" site="rr_foot"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0 0 0.3 1 0 0 0 0 0.6 -1.2 0 0.6 -1.2 0 0.6 -1.2 0 0.6 -1.2"
         ctrl="0 0.6 -1.2 0 0.6 -1.2 0 0.6 -1.2 0 0.6 -1.2"/>
  </keyframe>
</mujoco>
