<!--
  WidowX 250 6-DoF (Trossen Robotics) for MuJoCo 2.2.2, built from primitives.

  Meant to be <include>d by a scene (pick_place.xml, drawer.xml); the scene owns the table,
  the camera, <visual>, <size> and the keyframes (a keyframe must list qpos for every joint of
  the whole scene, so it cannot live here).

  Frame: base at the world origin on the table top (z = 0), arm facing +x, units m / kg / rad / N.
  Kinematics follow the WX250s link offsets (base->shoulder 0.072, shoulder->upper arm 0.03865,
  elbow at (0.04975, 0, 0.25), forearm 0.175, wrist 0.075, gripper 0.065).
  Pitch joints (shoulder, elbow, wrist_angle) turn about +y: a positive angle tips the distal
  link DOWN (towards -z).  Zero pose: upper arm up, forearm and gripper pointing along +x.
  waist turns about +z (positive = towards +y); forearm_roll and wrist_rotate turn about the
  link's +x axis (right-hand rule, looking from the wrist towards the fingertips).

  Gripper: two slide fingers. Joint value = distance (m) of the finger's inner pad face from the
  gripper centre line, 0.015 (closed, 30 mm opening) .. 0.037 (open, 74 mm). The fingers are
  coupled by an equality constraint and driven by ONE position actuator "gripper" acting on the
  fixed tendon "gripper" = mean of the two finger joints.  Its ctrl is a target half-opening;
  ctrl 0 (below the mechanical stop 0.015) is "closed": the fingers stop on the object or on the
  joint limit and squeeze with 0.5*kp*(halfwidth - 0) per finger (about 3.5 N on a 35 mm cube).

  Sites: ee (grasp centre between the finger pads, 15 mm up from the fingertips),
  left_fingertip, right_fingertip, palm (the finger plate's face, 25 mm behind ee).  The ee site frame is the gripper frame:
  x = approach direction (palm -> fingertips), y = finger opening direction (towards the left
  finger), z = x cross y.  "Pointing down" with waist = wrist_rotate = 0 is ee quat (w x y z)
  = (0.7071, 0, 0.7071, 0), i.e. x_ee = -z_world, y_ee = +y_world, z_ee = +x_world.
-->
<mujoco model="widowx250">
  <compiler autolimits="true" angle="radian"/>

  <!-- Settings that made grasps hold in 2.2.2 (see NOTES.md): elliptic cones + impratio 10,
       multi-point convex collision.  2.2.2 has no implicitfast / gravcomp: the controller adds
       qfrc_applied = qfrc_bias on the arm joints for gravity compensation. -->
  <option timestep="0.005" cone="elliptic" impratio="10">
    <flag multiccd="enable"/>
  </option>

  <default>
    <default class="wx250">
      <!-- robot geoms: contype 1 / conaffinity 0 => collide with the world (contype 1,
           conaffinity 1) but never with each other -->
      <geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" density="0"
            rgba="0.12 0.12 0.12 1"/>
      <joint damping="2" armature="0.05"/>
      <site group="3" size="0.004" rgba="1 0 0 1"/>
      <!-- kp 200, |force| <= 20 N m for the big joints -->
      <position kp="200" forcerange="-20 20"/>
      <default class="wrist">
        <position kp="50" forcerange="-10 10"/>
      </default>
      <default class="finger">
        <joint type="slide" damping="1" armature="0.01" range="0.015 0.037" ref="0.037"/>
        <geom type="box" size="0.025 0.004 0.01" rgba="0.55 0.55 0.6 1"/>
      </default>
      <default class="accent">
        <geom rgba="0.6 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="wx250">
      <inertial pos="0 0 0.03" mass="0.54" diaginertia="0.002 0.002 0.002"/>
      <!-- base plate standing on the table top (z = 0) -->
      <geom name="base" type="box" size="0.065 0.065 0.02" pos="0 0 0.02"/>
      <geom type="cylinder" size="0.045 0.016" pos="0 0 0.056"/>
      <body name="shoulder_link" pos="0 0 0.072">
        <inertial pos="0 0 0.02" mass="0.48" diaginertia="0.0006 0.0006 0.0006"/>
        <joint name="waist" axis="0 0 1" range="-3.1416 3.1416"/>
        <geom type="cylinder" size="0.04 0.012" pos="0 0 0.014"/>
        <geom type="box" size="0.025 0.045 0.022" pos="0 0 0.042"/>
        <body name="upper_arm_link" pos="0 0 0.03865">
          <inertial pos="0.0259 0 0.143" mass="0.43" diaginertia="0.0034 0.0034 0.0006"/>
          <joint name="shoulder" axis="0 1 0" range="-1.885 1.990"/>
          <geom type="cylinder" size="0.022 0.03" zaxis="0 1 0"/>
          <!-- upper arm: straight link from the shoulder to the elbow at (0.04975, 0, 0.25) -->
          <geom type="capsule" size="0.02" fromto="0 0 0.02 0.04975 0 0.235"/>
          <body name="upper_forearm_link" pos="0.04975 0 0.25">
            <inertial pos="0.09 0 0" mass="0.23" diaginertia="0.0001 0.0008 0.0008"/>
            <joint name="elbow" axis="0 1 0" range="-2.147 1.606"/>
            <geom type="cylinder" size="0.02 0.028" zaxis="0 1 0"/>
            <geom type="capsule" size="0.018" fromto="0.02 0 0 0.16 0 0"/>
            <body name="lower_forearm_link" pos="0.175 0 0">
              <inertial pos="0.03 0 0" mass="0.22" diaginertia="0.0001 0.0002 0.0002"/>
              <joint name="forearm_roll" axis="1 0 0" range="-3.1416 3.1416"/>
              <geom type="capsule" size="0.018" fromto="0 0 0 0.055 0 0" class="accent"/>
              <body name="wrist_link" pos="0.075 0 0">
                <inertial pos="0.045 0 0.01" mass="0.085" diaginertia="3e-5 3e-5 3e-5"/>
                <joint name="wrist_angle" axis="0 1 0" range="-1.745 2.147"/>
                <geom type="cylinder" size="0.018 0.024" zaxis="0 1 0"/>
                <geom type="capsule" size="0.016" fromto="0.015 0 0 0.05 0 0"/>
                <body name="gripper_link" pos="0.065 0 0">
                  <inertial pos="0.03 0 0" mass="0.15" diaginertia="0.0001 0.0001 0.0001"/>
                  <joint name="wrist_rotate" axis="1 0 0" range="-3.1416 3.1416"/>
                  <!-- gripper servo body, then the cross plate the fingers slide on (x 0.054..0.066) -->
                  <geom type="box" size="0.024 0.022 0.02" pos="0.026 0 0"/>
                  <geom type="box" size="0.006 0.046 0.012" pos="0.060 0 0"/>
                  <!-- grasp centre: 25 mm beyond the plate, 15 mm up from the fingertips -->
                  <site name="ee" pos="0.091 0 0" rgba="0 1 0 1"/>
                  <!-- the plate's face towards the fingertips: the first thing a body taller than
                       the pads meets between the fingers (the bottle's grasp, scripts version 15) -->
                  <site name="palm" pos="0.066 0 0" size="0.004" group="3"/>
                  <!-- finger body origins sit on the pad face, at y = +-q; pads span x 0.056..0.106 -->
                  <body name="left_finger_link" pos="0 0.037 0">
                    <inertial pos="0.081 0.004 0" mass="0.016" diaginertia="4e-6 4e-6 4e-6"/>
                    <joint name="left_finger" class="finger" axis="0 1 0"/>
                    <geom name="left_pad" class="finger" pos="0.081 0.004 0"/>
                    <site name="left_fingertip" pos="0.106 0 0"/>
                  </body>
                  <body name="right_finger_link" pos="0 -0.037 0">
                    <inertial pos="0.081 -0.004 0" mass="0.016" diaginertia="4e-6 4e-6 4e-6"/>
                    <joint name="right_finger" class="finger" axis="0 -1 0"/>
                    <geom name="right_pad" class="finger" pos="0.081 -0.004 0"/>
                    <site name="right_fingertip" pos="0.106 0 0"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- length = mean of the two finger joints = half the pad opening -->
    <fixed name="gripper">
      <joint joint="left_finger" coef="0.5"/>
      <joint joint="right_finger" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <!-- right_finger = left_finger (both measured from qpos0 = 0.037) -->
    <joint name="finger_coupling" joint1="right_finger" joint2="left_finger" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <position name="waist" class="wx250" joint="waist" ctrlrange="-3.1416 3.1416"/>
    <position name="shoulder" class="wx250" joint="shoulder" ctrlrange="-1.885 1.990"/>
    <position name="elbow" class="wx250" joint="elbow" ctrlrange="-2.147 1.606"/>
    <position name="forearm_roll" class="wrist" joint="forearm_roll" ctrlrange="-3.1416 3.1416"/>
    <position name="wrist_angle" class="wrist" joint="wrist_angle" ctrlrange="-1.745 2.147"/>
    <position name="wrist_rotate" class="wrist" joint="wrist_rotate" ctrlrange="-3.1416 3.1416"/>
    <!-- tendon force F gives 0.5 F on each finger: kp 400 ~ 200 N/m per finger, |F| <= 16 N -->
    <position name="gripper" class="wx250" tendon="gripper" kp="400" forcerange="-16 16"
              ctrlrange="0 0.037"/>
  </actuator>

  <custom>
    <!-- gripper actuator targets for "open" / "closed" (see header) -->
    <numeric name="gripper_open" data="0.037"/>
    <numeric name="gripper_closed" data="0"/>
    <!-- The neutral arm pose, numeric "neutral_qpos" (waist shoulder elbow forearm_roll
         wrist_angle wrist_rotate), is the scene's: each scene sets it with its keyframes. -->
  </custom>
</mujoco>
