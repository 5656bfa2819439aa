<!-- HEBI Daisy on flat ground (MuJoCo Menagerie convention: the robot in daisy.xml, the world here).
     View:  python -m mujoco.viewer --mjcf=assets/daisy/scene.xml  then, in the left panel's
     Simulation section, press "Load key" (key 0 = "home", the settled stance with its PD targets):
     the viewer starts at qpos0 with ctrl 0 (legs straight out), where Daisy cannot stand. -->
<mujoco model="daisy scene">
  <include file="daisy.xml"/>

  <statistic center="0 0 0.2" extent="1.4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="140" elevation="-20"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- contype/conaffinity set here on purpose: daisy.xml's default geom class (contype 2,
         conaffinity 1, no robot-robot contacts) would otherwise apply to this plane too, and a
         2/1 plane never touches 2/1 robot geoms: the robot would fall through it. Same values and
         friction as the training scene (helom/model/scene.py: ground 1/2, friction 1). -->
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="1" conaffinity="2"
      friction="1 0.005 0.0001" rgba="1 1 1 1"/>
  </worldbody>
</mujoco>
