<!-- Viewing scene: the rig plus floor, lights and cameras. Load this in the MuJoCo viewer. -->
<mujoco model="pneumatic_suspension_rig_scene">
  <include file="rig.xml"/>
  <visual>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.6 0.6 0.6"/>
    <global azimuth="120" elevation="-15"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.20 0.22 0.25" rgb2="0.28 0.30 0.33" width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor" contype="0" conaffinity="0"/>
    <light name="fill" pos="-2 2 3" dir="1 -1 -1" diffuse="0.4 0.4 0.4"/>
    <camera name="front" pos="0.4 -2.6 1.0" xyaxes="1 0 0 0 0.3 1"/>
  </worldbody>
</mujoco>
