<!--
  Passive-ankle biped: the active-ankle body with no ankle actuation at all.
  Stands in for the role of the Sarcos Athena (passive ankles) in Khadiv et al. 2016; it is not a replica.
  Every body has an explicit <inertial> so that MuJoCo and Pinocchio read identical inertias.
  Every joint sits at its body's origin. Only the four corner spheres of each sole collide.
  The ankles have no motor, only a small viscous damping (0.3 N m s/rad) that the controller models.
  Foot and ankle link have their centres of mass on the vertical through the ankle axes, below them,
  so a swinging foot hangs level.
  Elliptic friction cones with impratio 10: under MuJoCo's default soft pyramidal friction an
  unloading foot on passive ankles creeps (measured: 6 mm in 0.5 s standing, 15 cm during the first
  weight shift), since no ankle torque can hold it.
-->
<mujoco model="biped_passive_ankles">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic" impratio="10"/>

  <default>
    <joint damping="0" armature="0" frictionloss="0" limited="true"/>
    <geom contype="0" conaffinity="0" group="1" density="0"/>
    <motor ctrllimited="true"/>
    <default class="sole_corner">
      <geom type="sphere" size="0.01" contype="1" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            group="3" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" pos="0 0 0.84">
      <freejoint name="root"/>
      <inertial pos="-0.0491 0 0.1667" mass="30" diaginertia="0.917 0.770 0.304"/>
      <geom name="pelvis" type="box" size="0.06 0.15 0.05" rgba="0.35 0.35 0.40 1"/>
      <geom name="torso" type="box" pos="-0.074 0 0.25" size="0.10 0.15 0.20" rgba="0.20 0.45 0.75 1"/>
      <site name="imu" pos="0 0 0"/>

      <body name="left_hip_yaw_link" pos="0 0.1 -0.05">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
        <geom type="cylinder" size="0.04 0.03" rgba="0.55 0.55 0.60 1"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" axis="1 0 0" range="-0.5 0.8"/>
          <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
          <geom type="cylinder" size="0.04 0.04" euler="0 1.5708 0" rgba="0.55 0.55 0.60 1"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <inertial pos="0 0 -0.2" mass="6" diaginertia="0.08 0.08 0.01"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05" rgba="0.85 0.45 0.20 1"/>
            <body name="left_shank" pos="0 0 -0.4">
              <joint name="left_knee" axis="0 1 0" range="0 2.5"/>
              <inertial pos="0 0 -0.2" mass="3" diaginertia="0.04 0.04 0.005"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04" rgba="0.95 0.75 0.25 1"/>
              <body name="left_ankle_link" pos="0 0 -0.4">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-1.0 0.8" damping="0.3"/>
                <inertial pos="0 0 0" mass="0.5" diaginertia="0.0005 0.0005 0.0005"/>
                <geom type="cylinder" size="0.03 0.03" euler="1.5708 0 0" rgba="0.55 0.55 0.60 1"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.5 0.5" damping="0.3"/>
                  <inertial pos="0 0 -0.045" mass="1" diaginertia="0.0009 0.0034 0.0042"/>
                  <geom name="left_sole" type="box" pos="0 0 -0.045" size="0.1 0.05 0.015"
                        rgba="0.30 0.70 0.35 1"/>
                  <geom class="sole_corner" name="left_toe_left" pos="0.1 0.05 -0.05"/>
                  <geom class="sole_corner" name="left_toe_right" pos="0.1 -0.05 -0.05"/>
                  <geom class="sole_corner" name="left_heel_left" pos="-0.1 0.05 -0.05"/>
                  <geom class="sole_corner" name="left_heel_right" pos="-0.1 -0.05 -0.05"/>
                  <site name="left_sole" pos="0 0 -0.06"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.1 -0.05">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
        <geom type="cylinder" size="0.04 0.03" rgba="0.55 0.55 0.60 1"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" axis="1 0 0" range="-0.8 0.5"/>
          <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
          <geom type="cylinder" size="0.04 0.04" euler="0 1.5708 0" rgba="0.55 0.55 0.60 1"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <inertial pos="0 0 -0.2" mass="6" diaginertia="0.08 0.08 0.01"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05" rgba="0.60 0.30 0.70 1"/>
            <body name="right_shank" pos="0 0 -0.4">
              <joint name="right_knee" axis="0 1 0" range="0 2.5"/>
              <inertial pos="0 0 -0.2" mass="3" diaginertia="0.04 0.04 0.005"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04" rgba="0.80 0.55 0.90 1"/>
              <body name="right_ankle_link" pos="0 0 -0.4">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-1.0 0.8" damping="0.3"/>
                <inertial pos="0 0 0" mass="0.5" diaginertia="0.0005 0.0005 0.0005"/>
                <geom type="cylinder" size="0.03 0.03" euler="1.5708 0 0" rgba="0.55 0.55 0.60 1"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.5 0.5" damping="0.3"/>
                  <inertial pos="0 0 -0.045" mass="1" diaginertia="0.0009 0.0034 0.0042"/>
                  <geom name="right_sole" type="box" pos="0 0 -0.045" size="0.1 0.05 0.015"
                        rgba="0.30 0.70 0.35 1"/>
                  <geom class="sole_corner" name="right_toe_left" pos="0.1 0.05 -0.05"/>
                  <geom class="sole_corner" name="right_toe_right" pos="0.1 -0.05 -0.05"/>
                  <geom class="sole_corner" name="right_heel_left" pos="-0.1 0.05 -0.05"/>
                  <geom class="sole_corner" name="right_heel_right" pos="-0.1 -0.05 -0.05"/>
                  <site name="right_sole" pos="0 0 -0.06"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-80 80"/>
    <motor name="left_hip_roll" joint="left_hip_roll" ctrlrange="-150 150"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-200 200"/>
    <motor name="left_knee" joint="left_knee" ctrlrange="-250 250"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-80 80"/>
    <motor name="right_hip_roll" joint="right_hip_roll" ctrlrange="-150 150"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-200 200"/>
    <motor name="right_knee" joint="right_knee" ctrlrange="-250 250"/>
  </actuator>
  <keyframe>
    <!-- nominal standing posture: feet flat under the hips, knees bent, soles on the floor -->
    <key name="home" qpos="0 0 0.84 1 0 0 0 0 0 -0.421442 0.842884 -0.421442 0 0 0 -0.421442 0.842884 -0.421442 0"/>
  </keyframe>
</mujoco>
