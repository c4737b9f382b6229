<!--
  Drawer scene (COG "take the object out of the drawer"): WidowX 250, a cabinet with two drawers
  that slide towards -y (towards the arm's centre line), a tray, a bottle-sized obstruction and two
  distractor objects.  World frame = robot frame: base at the origin on the table top (z = 0),
  arm facing +x.  Cabinet occupies x 0.24..0.42, y 0.15..0.35 (front face at y = 0.15).

  Bottom drawer: handle = bar along x, 40 mm out from the drawer front (34 mm clear gap: closed
  fingers, 20 mm thick, hook into it top-down).  Holds target_object.
  Top drawer: no handle.  Opened (q >= 0.06) its floor (z >= 0.079) lies right above the bottom
  drawer's handle and the gap behind it, so a gripper cannot get down to the handle.
  Both slides: q = opening (m) along -y, 0 = closed, range 0..0.10 (= drawer_open_distance).
  See NOTES.md for names and initial conditions.
-->
<mujoco model="cog_drawer">
  <include file="widowx250.xml"/>

  <size njmax="500" nconmax="120"/>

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
      <default class="carcass">
        <geom type="box" rgba="0.85 0.85 0.8 1"/>
      </default>
      <default class="drawer">
        <!-- damping 5: 0 overshoots, >= 20 lags; frictionloss 0.5 keeps a drawer where it is
             left; armature adds a little inertia against contact kicks -->
        <joint type="slide" axis="0 -1 0" range="0 0.10" damping="5" frictionloss="0.5"
               armature="0.05"/>
        <geom type="box" rgba="0.55 0.42 0.3 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0.3 0 1.2" dir="0 0 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <geom name="table" class="scene" type="plane" size="0.45 0.55 0.1" pos="0.25 0 0"
          material="table"/>

    <!-- cabinet: static carcass; drawer frames sit on its front plane (world y = 0.15) -->
    <body name="cabinet" childclass="scene" pos="0.33 0.25 0">
      <geom class="carcass" size="0.005 0.1 0.08" pos="-0.085 0 0.08"/>
      <geom class="carcass" size="0.005 0.1 0.08" pos="0.085 0 0.08"/>
      <geom class="carcass" size="0.09 0.005 0.08" pos="0 0.095 0.08"/>
      <geom class="carcass" size="0.09 0.1 0.005" pos="0 0 0.155"/>
      <geom class="carcass" size="0.08 0.095 0.002" pos="0 0.005 0.0735"/>
      <site name="cabinet" size="0.005" group="3"/>

      <!-- bottom drawer: 0.6 kg; drawer frame origin = centre of the front panel's bottom edge
           line at the carcass front; +y inside the frame points into the cabinet -->
      <body name="bottom_drawer" childclass="drawer" pos="0 -0.1 0">
        <inertial pos="0 0.08 0.03" mass="0.6" diaginertia="0.003 0.002 0.004"/>
        <joint name="bottom_drawer_slide"/>
        <geom name="bottom_drawer_front" size="0.085 0.005 0.032" pos="0 0 0.036"/>
        <geom size="0.075 0.085 0.003" pos="0 0.09 0.007"/>
        <geom size="0.003 0.085 0.025" pos="-0.072 0.09 0.035"/>
        <geom size="0.003 0.085 0.025" pos="0.072 0.09 0.035"/>
        <geom size="0.075 0.003 0.025" pos="0 0.172 0.035"/>
        <!-- bar handle, r 6 mm, 10 cm long, 40 mm in front of the panel's outer face -->
        <geom name="bottom_handle" type="capsule" size="0.006" fromto="-0.05 -0.045 0.036 0.05 -0.045 0.036"
              rgba="0.3 0.3 0.3 1"/>
        <geom type="capsule" size="0.005" fromto="-0.05 -0.005 0.036 -0.05 -0.045 0.036" rgba="0.3 0.3 0.3 1"/>
        <geom type="capsule" size="0.005" fromto="0.05 -0.005 0.036 0.05 -0.045 0.036" rgba="0.3 0.3 0.3 1"/>
        <site name="bottom_handle" pos="0 -0.045 0.036" size="0.005" group="3"/>
        <!-- hook point: centre of the gap between bar and panel, where the closed fingers go -->
        <site name="bottom_handle_hook" pos="0 -0.025 0.036" size="0.005" group="3"/>
        <site name="bottom_drawer_front" pos="0 -0.005 0.036" size="0.005" group="3"/>
        <site name="bottom_drawer_inside" pos="0 0.055 0.010" size="0.005" group="3"/>
      </body>

      <!-- top drawer: same box 75 mm higher, no handle -->
      <body name="top_drawer" childclass="drawer" pos="0 -0.1 0.075">
        <inertial pos="0 0.08 0.03" mass="0.6" diaginertia="0.003 0.002 0.004"/>
        <joint name="top_drawer_slide"/>
        <geom name="top_drawer_front" size="0.085 0.005 0.034" pos="0 0 0.036"/>
        <geom name="top_drawer_floor" size="0.075 0.085 0.003" pos="0 0.09 0.007"/>
        <geom size="0.003 0.085 0.025" pos="-0.072 0.09 0.035"/>
        <geom size="0.003 0.085 0.025" pos="0.072 0.09 0.035"/>
        <geom size="0.075 0.003 0.025" pos="0 0.172 0.035"/>
        <site name="top_drawer_front" pos="0 -0.005 0.036" size="0.005" group="3"/>
        <!-- where to push (fingers closed, pointing down) to close the top drawer -->
        <site name="top_drawer_push" pos="0 -0.005 0.030" size="0.005" group="3"/>
      </body>
    </body>

    <!-- tray: 12 x 12 cm inside, 30 mm walls; static -->
    <body name="tray" childclass="tray" pos="0.22 -0.13 0">
      <geom name="tray_floor" size="0.07 0.07 0.005" pos="0 0 0.005"/>
      <geom size="0.005 0.07 0.015" pos="0.065 0 0.025"/>
      <geom size="0.005 0.07 0.015" pos="-0.065 0 0.025"/>
      <geom size="0.06 0.005 0.015" pos="0 0.065 0.025"/>
      <geom size="0.06 0.005 0.015" pos="0 -0.065 0.025"/>
      <site name="tray_center" pos="0 0 0.01" size="0.005" group="3"/>
    </body>

    <!-- target: 35 mm cube, 50 g, in the bottom drawer (closed drawer: world (0.33, 0.205)) -->
    <body name="target_object" childclass="scene" pos="0.33 0.205 0.0275">
      <freejoint name="target_object_free"/>
      <geom name="target_object" type="box" size="0.0175 0.0175 0.0175" mass="0.05" rgba="0.2 0.7 0.3 1"/>
      <site name="target_object" size="0.004" group="3"/>
    </body>

    <!-- obstruction: bottle-sized cylinder, r 30 mm, 100 mm tall, 250 g (the arm's payload),
         friction 2 (rubbery): with mu 1 or 100 g the hooked drawer simply shoves it aside and opens
         fully; with 250 g / mu 2 the pull stalls at ~40 % open.  Otherwise parked at a
         random spot off the drawer's path (obstruction_parked_low/high); blocked-2 stands it in front of the bottom handle.
         condim 6 (torsional friction 0.02, rolling 0.002): with condim 3 (no torsional friction at
         the pads) a held bottle swung about the pads' axis and was set down lying in ~60 % of the
         scripted moves, and a lying bottle rolled on without resistance, often off the table
         (results/README.md, scripts version 10). -->
    <body name="obstruction" childclass="scene" pos="0.35 -0.161 0.05">
      <freejoint name="obstruction_free"/>
      <geom name="obstruction" type="cylinder" size="0.03 0.05" mass="0.25" condim="6" friction="2 0.02 0.002" rgba="0.85 0.2 0.2 1"/>
      <site name="obstruction" size="0.004" group="3"/>
      <site name="obstruction_top" pos="0 0 0.05" size="0.004" group="3"/>
    </body>

    <!-- distractors for prior data: 40 mm tall cylinder (r 18 mm, 40 g) and a 30 mm cube (35 g) -->
    <body name="distractor_0" childclass="scene" pos="0.35 -0.05 0.02">
      <freejoint name="distractor_0_free"/>
      <geom name="distractor_0" type="cylinder" size="0.018 0.02" mass="0.04" rgba="0.9 0.8 0.15 1"/>
      <site name="distractor_0" size="0.004" group="3"/>
    </body>
    <body name="distractor_1" childclass="scene" pos="0.35 -0.10 0.015">
      <freejoint name="distractor_1_free"/>
      <geom name="distractor_1" type="box" size="0.015 0.015 0.015" mass="0.035" rgba="0.6 0.3 0.8 1"/>
      <site name="distractor_1" size="0.004" group="3"/>
    </body>

    <camera name="agent" pos="0.634 -0.215 0.433" xyaxes="0.574 0.819 0 -0.527 0.369 0.766" fovy="60"/>
  </worldbody>

  <contact>
    <!-- drawers ride on their slide joints; their boxes overlap the carcass and each other -->
    <exclude body1="cabinet" body2="bottom_drawer"/>
    <exclude body1="cabinet" body2="top_drawer"/>
    <exclude body1="bottom_drawer" body2="top_drawer"/>
  </contact>

  <custom>
    <!-- neutral arm pose (waist shoulder elbow forearm_roll wrist_angle wrist_rotate), as the
         keyframes: ee at (0.28, 0, 0.17) pointing straight down, fingers opening along x (yaw
         +90°, wrist_rotate −90°), the orientation every drawer skill works in (the bar handles,
         the bottle, the target), so that no skill turns the wrist 90° and back (scripts
         version 11: results/README.md, session 11) -->
    <numeric name="neutral_qpos" data="0 -0.0673 0.2176 0 1.4205 -1.5708"/>
    <numeric name="workspace_low" data="0.20 -0.18 0.02"/>
    <numeric name="workspace_high" data="0.38 0.18 0.18"/>
    <!-- slide travel counted as fully open (both drawers); opened fraction = q / this -->
    <numeric name="drawer_open_distance" data="0.10"/>
    <!-- target_object centre in the bottom drawer's frame (world = body bottom_drawer xpos + this) -->
    <numeric name="target_object_in_drawer" data="0 0.055 0.0275"/>
    <!-- blocked 2: obstruction centre (world) in front of the closed bottom drawer's handle -->
    <numeric name="obstruction_blocking" data="0.33 0.055 0.05"/>
    <!-- otherwise the obstruction stands at a uniform random xy in this box (world), upright at the
         z of obstruction_blocking: reachable, off the bottom drawer's path, clear of the tray
         (wall outer face x 0.29) and of the distractor box (the bottle's surface stays >= 2 mm
         from distractor_0); move_obstruction sets it down in the same box -->
    <numeric name="obstruction_parked_low" data="0.33 -0.172"/>
    <numeric name="obstruction_parked_high" data="0.37 -0.150"/>
    <!-- distractor spawn box (xy, world), and their centre heights -->
    <numeric name="distractor_region_low" data="0.32 -0.10"/>
    <numeric name="distractor_region_high" data="0.38 -0.03"/>
    <numeric name="distractor_half_height" data="0.02 0.015"/>
    <!-- an object "in the tray" (for the scripted distractor pick-and-place): centre within this
         xy radius of tray_center and below this z (same tray and numbers as pick_place.xml) -->
    <numeric name="tray_success" data="0.05 0.06"/>
    <!-- success: target_object above this z and within radius of site ee -->
    <numeric name="drawer_success" data="0.10 0.10"/>
  </custom>

  <keyframe>
    <!-- qpos: 6 arm, 2 fingers, bottom_drawer_slide, top_drawer_slide, then free joints
         target_object, obstruction, distractor_0, distractor_1 (pos xyz + quat wxyz each) -->
    <key name="neutral"
         qpos="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037 0.037  0 0
               0.33 0.205 0.0275 1 0 0 0   0.35 -0.161 0.05 1 0 0 0
               0.35 -0.05 0.02 1 0 0 0     0.35 -0.10 0.015 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037"/>
    <!-- training condition: bottom drawer fully open, target in it at (0.33, 0.105) -->
    <key name="open_drawer"
         qpos="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037 0.037  0.10 0
               0.33 0.105 0.0275 1 0 0 0   0.35 -0.161 0.05 1 0 0 0
               0.35 -0.05 0.02 1 0 0 0     0.35 -0.10 0.015 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037"/>
    <!-- "neutral" above is the closed-drawer condition -->
    <!-- blocked 1: top drawer open, its floor over the bottom drawer's handle -->
    <key name="blocked_top"
         qpos="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037 0.037  0 0.10
               0.33 0.205 0.0275 1 0 0 0   0.35 -0.161 0.05 1 0 0 0
               0.35 -0.05 0.02 1 0 0 0     0.35 -0.10 0.015 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037"/>
    <!-- blocked 2: bottle in front of the closed bottom drawer's handle (obstruction_blocking) -->
    <key name="blocked_obstruction"
         qpos="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037 0.037  0 0
               0.33 0.205 0.0275 1 0 0 0   0.33 0.055 0.05 1 0 0 0
               0.35 -0.05 0.02 1 0 0 0     0.35 -0.10 0.015 1 0 0 0"
         ctrl="0 -0.0673 0.2176 0 1.4205 -1.5708 0.037"/>
  </keyframe>
</mujoco>
