<!-- A small scene for the MuJoCo-layer tests and the physics/render benchmarks: a floor, a box and
     a capsule that fall and roll, lit, seen by a fixed camera. Not part of any task. -->
<mujoco model="test_scene">
  <compiler autolimits="true"/>
  <option timestep="0.002"/>
  <visual>
    <global offwidth="512" offheight="512"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.7 0.7 0.6" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.2"/>
  </asset>
  <worldbody>
    <light name="top" pos="0 0 2" dir="0 0 -1" directional="false" castshadow="true"/>
    <geom name="floor" type="plane" size="1 1 0.05" material="grid"/>
    <body name="box" pos="0 0 0.3">
      <freejoint name="box_free"/>
      <geom name="box" type="box" size="0.05 0.05 0.05" rgba="0.9 0.2 0.1 1"/>
    </body>
    <body name="capsule" pos="0.15 0.1 0.5" euler="0.4 0.3 0">
      <freejoint name="capsule_free"/>
      <geom name="capsule" type="capsule" size="0.03 0.08" rgba="0.1 0.8 0.3 1"/>
    </body>
    <camera name="overview" pos="0 -0.9 0.6" xyaxes="1 0 0 0 0.55 0.83" fovy="50"/>
  </worldbody>
</mujoco>
