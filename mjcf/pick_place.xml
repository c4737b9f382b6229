<!--
  Pick-and-place scene (COG "place in tray"): WidowX 250 on a table, one 35 mm cube, a tray.
  World frame = robot frame: base at the origin on the table top (z = 0), arm facing +x.
  See NOTES.md for the names the code uses and how each initial condition is set up.
-->
<mujoco model="cog_pick_place">
  <include file="widowx250.xml"/>

  <size njmax="300" nconmax="80"/>

  <visual>
    <global offwidth="1024" offheight="1024"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.8 0.9" rgb2="0.4 0.45 0.55"
             width="64" height="64"/>
    <texture name="wood" type="2d" builtin="flat" rgb1="0.62 0.5 0.36" width="16" height="16"/>
    <material name="table" texture="wood" rgba="1 1 1 1"/>
  </asset>

  <default>
    <default class="scene">
      <geom condim="3" friction="1 0.005 0.0001"/>
      <default class="tray">
        <geom type="box" rgba="0.25 0.35 0.7 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0.3 0 1.2" dir="0 0 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <!-- table top: a plane at z = 0 (cylinders on boxes get one contact point in 2.2.2) -->
    <geom name="table" class="scene" type="plane" size="0.45 0.55 0.1" pos="0.25 0 0"
          material="table"/>

    <!-- tray: 12 x 12 cm inside, 5 mm floor, 30 mm walls; static -->
    <body name="tray" childclass="tray" pos="0.30 -0.16 0">
      <geom name="tray_floor" size="0.07 0.07 0.005" pos="0 0 0.005"/>
      <geom size="0.005 0.07 0.015" pos="0.065 0 0.025"/>
      <geom size="0.005 0.07 0.015" pos="-0.065 0 0.025"/>
      <geom size="0.06 0.005 0.015" pos="0 0.065 0.025"/>
      <geom size="0.06 0.005 0.015" pos="0 -0.065 0.025"/>
      <site name="tray_center" pos="0 0 0.01" size="0.005" group="3"/>
    </body>

    <!-- the graspable object: 35 mm cube, 50 g -->
    <body name="object" pos="0.30 0.08 0.0175">
      <freejoint name="object_free"/>
      <geom name="object" class="scene" type="box" size="0.0175 0.0175 0.0175" mass="0.05"
            rgba="0.9 0.55 0.1 1"/>
      <site name="object" size="0.004" group="3"/>
    </body>

    <!-- agent camera: opposite the robot, looking back at it, pitch -40 deg, fovy 60 deg;
         xyaxes: image right = +y_world, image up = (-sin40, 0, cos40) -->
    <camera name="agent" pos="0.64 0 0.47" xyaxes="0 1 0 -0.643 0 0.766" fovy="60"/>
  </worldbody>

  <custom>
    <!-- neutral arm pose (waist shoulder elbow forearm_roll wrist_angle wrist_rotate), as the
         keyframes: ee at (0.28, 0, 0.17) pointing straight down, fingers opening along y -->
    <numeric name="neutral_qpos" data="0 -0.0673 0.2176 0 1.4205 0"/>
    <!-- end-effector (site ee) box, world coordinates: reachable pointing down everywhere -->
    <numeric name="workspace_low" data="0.20 -0.18 0.02"/>
    <numeric name="workspace_high" data="0.38 0.18 0.18"/>
    <!-- "object on the table" initial condition: uniform xy box for the object centre
         (z = object_half_height on the table), kept clear of the tray -->
    <numeric name="object_on_table_low" data="0.24 -0.02"/>
    <numeric name="object_on_table_high" data="0.38 0.16"/>
    <numeric name="object_half_height" data="0.0175"/>
    <!-- success: object centre within radius (xy) of tray_center and below max_z -->
    <numeric name="tray_success" data="0.05 0.06"/>
    <!-- "object in gripper": where in the closed gripper the cube starts, as the scripted grasps
         of the prior data leave it (the original starts this condition from states saved after
         real grasps). Cube centre minus site ee, in the gripper's frame at waist 0 (m): along the
         pads' plane (world x) and vertical, each as "mean std low high" (a normal draw clipped
         to [low, high], the 5th-95th percentiles). Measured over the 719 successful grasps of
         configs/pick_place_state.toml's prior data at their scripts' end by
         scripts/held_offset.py; tests/scripted.rs::held_cube_starts_where_scripted_grasps_leave_it
         checks it against scripted grasps. -->
    <numeric name="held_offset_along" data="0.0029 0.0065 -0.0080 0.0140"/>
    <numeric name="held_offset_down" data="-0.0068 0.0055 -0.0163 0.0015"/>
  </custom>

  <keyframe>
    <!-- qpos: 6 arm joints, left_finger, right_finger, object free joint (pos, quat) -->
    <key name="neutral"
         qpos="0 -0.0673 0.2176 0 1.4205 0 0.037 0.037  0.30 0.08 0.0175 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 0 0.037"/>
    <!-- "object in gripper" (training condition): arm neutral, cube centred on site ee
         (0.28, 0, 0.17), fingers on its faces (0.0164 = half-width 0.0175 less contact
         penetration), gripper ctrl closed -->
    <key name="object_in_gripper"
         qpos="0 -0.0673 0.2176 0 1.4205 0 0.0164 0.0164  0.28 0 0.17 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 0 0"/>
  </keyframe>
</mujoco>
