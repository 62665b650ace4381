<!-- The Fig. 2 rig on a floor, lit, with a camera looking along -y at the rig's x-z plane. -->
<mujoco model="sloshval_scene">
  <include file="rig.xml"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="90" elevation="-10" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0 -3 4" dir="0 0.6 -0.8" directional="true"/>
    <geom name="floor" type="plane" size="4 4 0.05" pos="0 0 -0.04" material="grid" contype="0" conaffinity="0"/>
    <camera name="side" pos="0 -3.6 1.0" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
