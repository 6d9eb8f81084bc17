<!--
  10-DoF biped of Li & Nguyen (Tables I and II), MuJoCo Menagerie conventions.
  Mass split (total 11.84 kg): trunk 9.84 kg; per leg 1.00 kg = hip-yaw link 0.15 + hip-roll link 0.15
  + thigh 0.35 + calf 0.25 + foot 0.10. The legs are 17 % of the mass, neglected by the MPC model.
  Trunk inertia Ixx 0.0443, Iyy 0.0535, Izz 0.0214 kg m2; trunk box 0.114 x 0.194 x 0.247 m.
  Joints per leg: hip_yaw (z), hip_roll (x), hip_pitch (y), knee (y), ankle (y).
  Thigh and calf 0.2 m. Line foot (capsule): toe 0.09 m ahead of and heel 0.05 m behind the ankle, sole 0.04 m below it; condim 4
  gives the sole torsional friction (0.02 m), as a rubber sole has: with only sliding friction a line foot
  touching at one point spins freely about the vertical.
  Unitree A1 actuators: 33.5 N m, 21 rad/s.
-->
<mujoco model="biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <custom>
    <!-- rad/s, the actuators' joint speed limit (Unitree A1, paper Table II); MuJoCo itself does not bound
         joint speeds: the simulator counts violations and the metrics report them -->
    <numeric name="joint_speed_limit" data="21"/>
  </custom>

  <default>
    <default class="biped">
      <joint damping="0.01" armature="0.005" frictionloss="0.0"/>
      <motor ctrlrange="-33.5 33.5"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" rgba="0.3 0.3 0.35 1"/>
      </default>
      <default class="collision">
        <geom group="3" contype="0" conaffinity="0" density="0"/>
        <default class="foot">
          <geom type="capsule" size="0.012" contype="1" conaffinity="1" condim="4" friction="0.8 0.02 0.001"
                priority="1" solref="0.005 1" rgba="0.1 0.1 0.1 1" group="3"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.5" childclass="biped">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="9.84" diaginertia="0.0443 0.0535 0.0214"/>
      <geom class="visual" type="box" size="0.057 0.097 0.1235" rgba="0.2 0.4 0.7 1"/>
      <!-- the trunk collides with the ground (only in a fall: it stops the body sinking through the floor) -->
      <geom name="trunk_collision" class="collision" type="box" size="0.057 0.097 0.1235" contype="1"
            conaffinity="1" condim="3"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <body name="left_hip_yaw_link" pos="0 0.07 -0.10">
        <inertial pos="0 0 -0.02" mass="0.15" diaginertia="1e-4 1e-4 1e-4"/>
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <geom class="visual" fromto="0 0 0 0 0 -0.04" size="0.02"/>
        <body name="left_hip_roll_link" pos="0 0 -0.04">
          <inertial pos="0 0 0" mass="0.15" diaginertia="1e-4 1e-4 1e-4"/>
          <joint name="left_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <geom class="visual" fromto="-0.03 0 0 0.03 0 0" size="0.02"/>
          <body name="left_thigh" pos="0 0 0">
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="1.3e-3 1.3e-3 1e-4"/>
            <joint name="left_hip_pitch" axis="0 1 0" range="-1.6 1.0"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.018"/>
            <body name="left_calf" pos="0 0 -0.2">
              <inertial pos="0 0 -0.08" mass="0.25" diaginertia="9e-4 9e-4 5e-5"/>
              <joint name="left_knee" axis="0 1 0" range="0.0 2.4"/>
              <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.015"/>
              <body name="left_foot" pos="0 0 -0.2">
                <inertial pos="0.02 0 -0.03" mass="0.10" diaginertia="5e-5 2e-4 2e-4"/>
                <joint name="left_ankle" axis="0 1 0" range="-1.2 1.2"/>
                <geom class="visual" fromto="0 0 0 0 0 -0.028" size="0.012"/>
                <geom class="visual" fromto="-0.05 0 -0.028 0.09 0 -0.028" size="0.012"/>
                <geom name="left_foot" class="foot" fromto="-0.05 0 -0.028 0.09 0 -0.028"/>
                <site name="left_foot" pos="0 0 -0.04" size="0.01"/>
                <site name="left_toe" pos="0.09 0 -0.04" size="0.005"/>
                <site name="left_heel" pos="-0.05 0 -0.04" size="0.005"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.07 -0.10">
        <inertial pos="0 0 -0.02" mass="0.15" diaginertia="1e-4 1e-4 1e-4"/>
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <geom class="visual" fromto="0 0 0 0 0 -0.04" size="0.02"/>
        <body name="right_hip_roll_link" pos="0 0 -0.04">
          <inertial pos="0 0 0" mass="0.15" diaginertia="1e-4 1e-4 1e-4"/>
          <joint name="right_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <geom class="visual" fromto="-0.03 0 0 0.03 0 0" size="0.02"/>
          <body name="right_thigh" pos="0 0 0">
            <inertial pos="0 0 -0.08" mass="0.35" diaginertia="1.3e-3 1.3e-3 1e-4"/>
            <joint name="right_hip_pitch" axis="0 1 0" range="-1.6 1.0"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.018"/>
            <body name="right_calf" pos="0 0 -0.2">
              <inertial pos="0 0 -0.08" mass="0.25" diaginertia="9e-4 9e-4 5e-5"/>
              <joint name="right_knee" axis="0 1 0" range="0.0 2.4"/>
              <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.015"/>
              <body name="right_foot" pos="0 0 -0.2">
                <inertial pos="0.02 0 -0.03" mass="0.10" diaginertia="5e-5 2e-4 2e-4"/>
                <joint name="right_ankle" axis="0 1 0" range="-1.2 1.2"/>
                <geom class="visual" fromto="0 0 0 0 0 -0.028" size="0.012"/>
                <geom class="visual" fromto="-0.05 0 -0.028 0.09 0 -0.028" size="0.012"/>
                <geom name="right_foot" class="foot" fromto="-0.05 0 -0.028 0.09 0 -0.028"/>
                <site name="right_foot" pos="0 0 -0.04" size="0.01"/>
                <site name="right_toe" pos="0.09 0 -0.04" size="0.005"/>
                <site name="right_heel" pos="-0.05 0 -0.04" size="0.005"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="biped" name="left_hip_yaw" joint="left_hip_yaw"/>
    <motor class="biped" name="left_hip_roll" joint="left_hip_roll"/>
    <motor class="biped" name="left_hip_pitch" joint="left_hip_pitch"/>
    <motor class="biped" name="left_knee" joint="left_knee"/>
    <motor class="biped" name="left_ankle" joint="left_ankle"/>
    <motor class="biped" name="right_hip_yaw" joint="right_hip_yaw"/>
    <motor class="biped" name="right_hip_roll" joint="right_hip_roll"/>
    <motor class="biped" name="right_hip_pitch" joint="right_hip_pitch"/>
    <motor class="biped" name="right_knee" joint="right_knee"/>
    <motor class="biped" name="right_ankle" joint="right_ankle"/>
  </actuator>

  <keyframe>
    <!-- standing: trunk CoM at 0.5 m, knees bent 73.7 deg, feet flat; qpos = root (x y z qw qx qy qz) + 10 joints -->
    <key name="home" qpos="0 0 0.5 1 0 0 0  0 0 -0.6435 1.2870 -0.6435  0 0 -0.6435 1.2870 -0.6435"
         ctrl="0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
