<!--
  ca-biped: a planar, human-proportioned 6-DoF biped on a 3-DoF planar floating base.

  Body: 1.75 m, 70 kg adult. Segment lengths, masses, centre-of-mass positions and
  radii of gyration from Winter, D. A. (2009), "Biomechanics and Motor Control of Human
  Movement", 4th ed., Table 4.1 (fractions of body height H and body mass M):

    segment  length          mass             COM from proximal   radius of gyration (COM)
    HAT      0.288 H (GT-GH) 0.678 M = 47.46  0.626 L = 0.3155 m  0.496 L -> Iyy 2.9658
    thigh    0.245 H=0.42875 0.100 M =  7.000 0.433 L = 0.1857 m  0.323 L -> Iyy 0.13426
    shank    0.246 H=0.43050 0.0465 M = 3.255 0.433 L = 0.1864 m  0.302 L -> Iyy 0.05502
    foot     0.152 H=0.26600 0.0145 M = 1.015 mid-foot            0.475 L -> Iyy 0.01620
    ankle height 0.039 H = 0.06825 m; hip height = thigh + shank + ankle = 0.9275 m.

  HAT = head, arms and trunk (one rigid body, the floating base; its frame is at the hip
  joints). Masses and inertias are explicit <inertial> elements; every geom has zero mass.

  Sign conventions (clinical, radians in code):
    base pitch   (root_pitch)  + = trunk leans forward   (axis +y)
    hip flexion  (*_hip)       + = thigh swings forward  (axis -y): foot ahead of the hip
    knee flexion (*_knee)      + = shank swings backward (axis +y): ankle behind the knee line
    ankle dorsiflexion (*_ankle) + = toe rises           (axis -y)
  Walking direction is +x; z is up.

  Contacts: only the heel and toe spheres of each foot (and the trunk, so that a fall is
  physical) collide with the floor; legs never collide with each other.

  Actuators are torque-limited motors (forcerange, N*m). Their affine bias term lets the
  controller place its PD law inside MuJoCo, so the servo runs at the physics rate:
      torque = clamp(ctrl - kp * q - kd * qdot, -limit, +limit)
  With kp = kd = 0 (the default) ctrl is the joint torque [N*m].
-->
<mujoco model="ca_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <joint damping="0.5" armature="0.01"/>
    <geom contype="0" conaffinity="0" mass="0" rgba="0.75 0.75 0.8 1"/>
    <general gaintype="fixed" gainprm="1" biastype="affine" biasprm="0 0 0" ctrllimited="false"/>
    <default class="contact_sphere">
      <geom type="sphere" size="0.025" contype="0" conaffinity="1" friction="0.9 0.005 0.0001"
            condim="3" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.55 0.6 0.65" rgb2="0.45 0.5 0.55"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="1" friction="0.9 0.005 0.0001"/>

    <body name="trunk" pos="0 0 0.9275">
      <camera name="side" pos="0 -3.5 0.1" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
      <joint name="root_x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" damping="0" armature="0"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <inertial pos="0 0 0.3155" mass="47.46" diaginertia="2.9658 2.9658 0.35"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.09 0 0 0.09 0" size="0.06"
            rgba="0.35 0.45 0.7 1"/>
      <geom name="torso" type="capsule" fromto="0 0 0.05 0 0 0.504" size="0.11"
            contype="0" conaffinity="1" rgba="0.35 0.45 0.7 1"/>
      <geom name="head" type="sphere" pos="0 0 0.66" size="0.1" contype="0" conaffinity="1"
            rgba="0.9 0.75 0.65 1"/>
      <site name="imu" pos="0 0 0.3155" size="0.01"/>

      <body name="left_thigh" pos="0 0.09 0">
        <joint name="left_hip" type="hinge" axis="0 -1 0" range="-0.52 2.09"/>
        <inertial pos="0 0 -0.18565" mass="7.0" diaginertia="0.13426 0.13426 0.02"/>
        <geom name="left_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.42875" size="0.06"
              rgba="0.3 0.6 0.9 1"/>
        <body name="left_shank" pos="0 0 -0.42875">
          <joint name="left_knee" type="hinge" axis="0 1 0" range="-0.087 2.44"/>
          <inertial pos="0 0 -0.1864" mass="3.255" diaginertia="0.05502 0.05502 0.005"/>
          <geom name="left_shank_geom" type="capsule" fromto="0 0 0 0 0 -0.4305" size="0.045"
                rgba="0.3 0.6 0.9 1"/>
          <body name="left_foot" pos="0 0 -0.4305">
            <joint name="left_ankle" type="hinge" axis="0 -1 0" range="-0.87 0.52"/>
            <inertial pos="0.073 0 -0.035" mass="1.015" diaginertia="0.0025 0.016204 0.016"/>
            <geom name="left_foot_geom" type="box" pos="0.073 0 -0.045" size="0.133 0.045 0.02"
                  rgba="0.3 0.6 0.9 1"/>
            <geom name="left_heel" class="contact_sphere" pos="-0.035 0 -0.04325"/>
            <geom name="left_toe" class="contact_sphere" pos="0.181 0 -0.04325"/>
            <site name="left_sole" pos="0.073 0 -0.06825" size="0.01"/>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.09 0">
        <joint name="right_hip" type="hinge" axis="0 -1 0" range="-0.52 2.09"/>
        <inertial pos="0 0 -0.18565" mass="7.0" diaginertia="0.13426 0.13426 0.02"/>
        <geom name="right_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.42875" size="0.06"
              rgba="0.9 0.45 0.3 1"/>
        <body name="right_shank" pos="0 0 -0.42875">
          <joint name="right_knee" type="hinge" axis="0 1 0" range="-0.087 2.44"/>
          <inertial pos="0 0 -0.1864" mass="3.255" diaginertia="0.05502 0.05502 0.005"/>
          <geom name="right_shank_geom" type="capsule" fromto="0 0 0 0 0 -0.4305" size="0.045"
                rgba="0.9 0.45 0.3 1"/>
          <body name="right_foot" pos="0 0 -0.4305">
            <joint name="right_ankle" type="hinge" axis="0 -1 0" range="-0.87 0.52"/>
            <inertial pos="0.073 0 -0.035" mass="1.015" diaginertia="0.0025 0.016204 0.016"/>
            <geom name="right_foot_geom" type="box" pos="0.073 0 -0.045" size="0.133 0.045 0.02"
                  rgba="0.9 0.45 0.3 1"/>
            <geom name="right_heel" class="contact_sphere" pos="-0.035 0 -0.04325"/>
            <geom name="right_toe" class="contact_sphere" pos="0.181 0 -0.04325"/>
            <site name="right_sole" pos="0.073 0 -0.06825" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="left_hip_motor" joint="left_hip" forcerange="-250 250"/>
    <general name="left_knee_motor" joint="left_knee" forcerange="-250 250"/>
    <general name="left_ankle_motor" joint="left_ankle" forcerange="-200 200"/>
    <general name="right_hip_motor" joint="right_hip" forcerange="-250 250"/>
    <general name="right_knee_motor" joint="right_knee" forcerange="-250 250"/>
    <general name="right_ankle_motor" joint="right_ankle" forcerange="-200 200"/>
  </actuator>

  <sensor>
    <!-- Net ground-reaction force on each foot, world frame [N]: found flag + 3-vector. -->
    <contact name="left_foot_grf" body1="left_foot" geom2="floor" data="found force"
             reduce="netforce" num="1"/>
    <contact name="right_foot_grf" body1="right_foot" geom2="floor" data="found force"
             reduce="netforce" num="1"/>
    <accelerometer name="trunk_accel" site="imu"/>
    <gyro name="trunk_gyro" site="imu"/>
  </sensor>

  <keyframe>
    <key name="stand" qpos="0 0 0  0 0 0  0 0 0"/>
  </keyframe>
</mujoco>
