<!--
  Fujitsu HOAP-2 humanoid for wbc: floating waist, 2 x 6-DOF legs, 2 x 4-DOF arms (20 hinges, 26 DOF).
  Kinematics, masses, CoMs and inertias: Choreonoid HOAP-2withoutsensor.body [C] (base inertia: parallel-axis
  merge of hoap2prim.body pelvis+torso+head, estimated); joint ranges and collision boxes: Webots Hoap2.proto [W].
  See docs/hoap2.md for every number and its source.
  Total mass 6.3400 kg (trunk 2.1793, legs 2 x 1.2445, arms 2 x 0.8359 incl. hand 0.0472;
  the parameter notes round this to ~6.24, their own link sum is 6.34).
  Frames: z up, x forward, y left; no link frame is rotated; at q = 0 the arms point forward (+x).
  Armature, joint damping and friction loss are 0 so this file is the exact model for both MuJoCo and Pinocchio.
  Motors: 9 N m torque limit for every joint ([W] placeholder; scenarios may set tighter ones).
  Floor contact and wall are configured by the scenario runner; robot geoms collide with the world only.
-->
<mujoco model="hoap2">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <default>
    <joint type="hinge" armature="0" damping="0" frictionloss="0" limited="true"/>
    <motor ctrlrange="-9 9" ctrllimited="true" gear="1"/>
    <geom contype="1" conaffinity="0" condim="3" friction="0.8 0.005 0.0001" rgba="0.75 0.75 0.8 1"/>
    <site type="sphere" rgba="1 0.2 0.2 1" group="3"/>
    <default class="link"><geom contype="0" conaffinity="0"/></default>
    <default class="sole"><geom contype="1" conaffinity="0" condim="6" rgba="0.3 0.3 0.35 1"/></default>
    <default class="hand"><geom contype="1" conaffinity="0" rgba="0.9 0.6 0.3 1"/></default>
  </default>
  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/><quality shadowsize="0"/></visual>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.85 0.85 0.85 1" contype="0" conaffinity="1" condim="6"/>
    <camera name="side" pos="0.35 -1.1 0.35" xyaxes="1 0.3 0 0 0 1"/>
    <body name="base" pos="0 0 0.2249">
      <freejoint name="root"/>
      <inertial pos="-0.0334 0.0001 0.1260" mass="2.1793" fullinertia="0.008165 0.010428 0.007266 -0.000075 0.001999 0.000068"/>
      <geom name="chest_geom" type="box" size="0.05 0.067 0.0675" pos="0.013 0 0.111" class="link"/>
      <geom name="back_geom" type="box" size="0.0315 0.067 0.0665" pos="-0.065 0 0.145" class="link"/>
      <geom name="head_geom" type="sphere" size="0.038" pos="0.008 0 0.219" class="link"/>
      <site name="base_origin" pos="0 0 0" size="0.004"/>
      <body name="r_hip_yaw_link" pos="0 -0.0390 0">
        <joint name="r_hip_yaw" axis="0 0 1" range="-1.5883 0.5411"/>
        <inertial pos="0.00384 0 0.02192" mass="0.039388" fullinertia="9.58e-6 2.775e-5 2.371e-5 0 1.30e-6 0"/>
        <body name="r_hip_roll_link">
          <joint name="r_hip_roll" axis="1 0 0" range="-0.5411 0.3665"/>
          <inertial pos="0.00347 -0.00050 -0.00329" mass="0.172696" fullinertia="4.52e-5 5.56e-5 6.31e-5 -3.4e-07 1.01e-6 6e-07"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" axis="0 1 0" range="-1.4312 1.2392"/>
            <inertial pos="0.00758 -0.00143 -0.0718" mass="0.4386" fullinertia="4.73e-4 4.36e-4 2.32e-4 -1e-05 1.47e-5 1.4e-05"/>
            <geom name="r_thigh_geom" type="box" size="0.026 0.0315 0.055" pos="0.013 0 -0.045" class="link"/>
            <body name="r_shank" pos="0 0 -0.100">
              <joint name="r_knee" axis="0 1 0" range="-0.0175 2.2689"/>
              <inertial pos="0.01172 -0.00282 -0.0429" mass="0.2859" fullinertia="2.953e-4 2.259e-4 1.841e-4 -8.3e-06 -3.3e-6 4.6e-06"/>
              <geom name="r_shank_geom" type="box" size="0.0275 0.0315 0.05" pos="0.008 0 -0.05" class="link"/>
              <body name="r_ankle_pitch_link" pos="0 0 -0.100">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.0647 1.0647"/>
                <inertial pos="0.00465 -0.00073 0.00324" mass="0.171128" fullinertia="4.59e-5 5.11e-5 5.95e-5 0 -4e-7 0"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.4363 0.4363"/>
                  <inertial pos="0.00382 -0.00008 -0.02487" mass="0.136753" fullinertia="5.98e-5 1.396e-4 1.550e-4 -3.8e-7 1.707e-5 7e-8"/>
                  <geom name="r_sole_geom" type="box" size="0.049 0.0315 0.005" pos="0.009 0 -0.032" class="sole"/>
                  <site name="r_sole" pos="0.009 0 -0.037" size="0.004"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="l_hip_yaw_link" pos="0 0.0390 0">
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.5411 1.5883"/>
        <inertial pos="0.00384 0 0.02192" mass="0.039388" fullinertia="9.58e-6 2.775e-5 2.371e-5 0 1.30e-6 0"/>
        <body name="l_hip_roll_link">
          <joint name="l_hip_roll" axis="1 0 0" range="-0.3665 0.5411"/>
          <inertial pos="0.00347 0.00063 -0.00329" mass="0.172696" fullinertia="4.52e-5 5.56e-5 6.31e-5 3.4e-07 1.01e-6 -6e-07"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.4312 1.2392"/>
            <inertial pos="0.00758 0.00134 -0.0718" mass="0.4386" fullinertia="4.73e-4 4.36e-4 2.32e-4 1e-05 1.47e-5 -1.4e-05"/>
            <geom name="l_thigh_geom" type="box" size="0.026 0.0315 0.055" pos="0.013 0 -0.045" class="link"/>
            <body name="l_shank" pos="0 0 -0.100">
              <joint name="l_knee" axis="0 1 0" range="-0.0175 2.2689"/>
              <inertial pos="0.01172 0.00297 -0.0429" mass="0.2859" fullinertia="2.953e-4 2.259e-4 1.841e-4 8.3e-06 -3.3e-6 -4.6e-06"/>
              <geom name="l_shank_geom" type="box" size="0.0275 0.0315 0.05" pos="0.008 0 -0.05" class="link"/>
              <body name="l_ankle_pitch_link" pos="0 0 -0.100">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.0647 1.0647"/>
                <inertial pos="0.00465 0.00078 0.00324" mass="0.171128" fullinertia="4.59e-5 5.11e-5 5.95e-5 0 -4e-7 0"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.4363 0.4363"/>
                  <inertial pos="0.00382 -0.00008 -0.02487" mass="0.136753" fullinertia="5.98e-5 1.396e-4 1.550e-4 -3.8e-7 1.707e-5 7e-8"/>
                  <geom name="l_sole_geom" type="box" size="0.049 0.0315 0.005" pos="0.009 0 -0.032" class="sole"/>
                  <site name="l_sole" pos="0.009 0 -0.037" size="0.004"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_shoulder_pitch_link" pos="0 -0.0995 0.145">
        <joint name="r_shoulder_pitch" axis="0 1 0" range="-1.5882 2.6354"/>
        <inertial pos="0.00006 0.01101 -0.03594" mass="0.199031" fullinertia="1.421e-4 1.179e-4 6.52e-5 0 0 -3.39e-05"/>
        <body name="r_shoulder_roll_link">
          <joint name="r_shoulder_roll" axis="0 0 1" range="-1.6755 0.0175"/>
          <inertial pos="0.00991 0 -0.00228" mass="0.201439" fullinertia="1.356e-4 1.533e-4 7.08e-5 0 1.537e-5 0"/>
          <body name="r_upper_arm">
            <joint name="r_upper_arm_yaw" axis="1 0 0" range="-1.5882 1.5882"/>
            <inertial pos="0.0686 0.00297 0" mass="0.2206" fullinertia="5.66e-5 1.096e-4 1.224e-4 8.3e-7 0 0"/>
            <geom name="r_upper_arm_geom" type="box" size="0.0335 0.021 0.0175" pos="0.066 0 0" class="link"/>
            <body name="r_forearm" pos="0.101 0 0">
              <joint name="r_elbow" axis="0 1 0" range="-2.0071 0.0175"/>
              <inertial pos="0.04624 0.00506 -0.00530" mass="0.1676" fullinertia="3.41e-5 2.71e-4 2.81e-4 1.85e-05 -2.4e-6 -1.3e-06"/>
              <geom name="r_forearm_geom" type="box" size="0.03 0.021 0.015" pos="0.05 0 -0.003" class="link"/>
              <body name="r_hand_link" pos="0.100 0 0">
                <inertial pos="0 0 0" mass="0.0472" fullinertia="6e-6 2.7e-5 3.1e-5 -7e-6 0 0"/>
                <geom name="r_hand_geom" type="box" size="0.031 0.005 0.01" pos="0.015 0 0" class="hand"/>
                <site name="r_hand" pos="0.010 0 0" size="0.004"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="l_shoulder_pitch_link" pos="0 0.0995 0.145">
        <joint name="l_shoulder_pitch" axis="0 1 0" range="-1.5882 2.6354"/>
        <inertial pos="0.00006 -0.01101 -0.03594" mass="0.199031" fullinertia="1.421e-4 1.179e-4 6.52e-5 0 0 3.39e-05"/>
        <body name="l_shoulder_roll_link">
          <joint name="l_shoulder_roll" axis="0 0 1" range="-0.0175 1.6755"/>
          <inertial pos="0.00991 0 -0.00228" mass="0.201439" fullinertia="1.356e-4 1.533e-4 7.08e-5 0 1.537e-5 0"/>
          <body name="l_upper_arm">
            <joint name="l_upper_arm_yaw" axis="1 0 0" range="-1.5882 1.5882"/>
            <inertial pos="0.0686 -0.00295 0" mass="0.2206" fullinertia="5.66e-5 1.096e-4 1.224e-4 8.3e-7 0 0"/>
            <geom name="l_upper_arm_geom" type="box" size="0.0335 0.021 0.0175" pos="0.066 0 0" class="link"/>
            <body name="l_forearm" pos="0.101 0 0">
              <joint name="l_elbow" axis="0 1 0" range="-2.0071 0.0175"/>
              <inertial pos="0.04624 -0.00507 -0.00530" mass="0.1676" fullinertia="3.41e-5 2.71e-4 2.81e-4 -1.85e-05 -2.4e-6 1.3e-06"/>
              <geom name="l_forearm_geom" type="box" size="0.03 0.021 0.015" pos="0.05 0 -0.003" class="link"/>
              <body name="l_hand_link" pos="0.100 0 0">
                <inertial pos="0 0 0" mass="0.0472" fullinertia="6e-6 2.7e-5 3.1e-5 -7e-6 0 0"/>
                <geom name="l_hand_geom" type="box" size="0.031 0.005 0.01" pos="0.015 0 0" class="hand"/>
                <site name="l_hand" pos="0.010 0 0" size="0.004"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="r_hip_yaw" joint="r_hip_yaw"/>
    <motor name="r_hip_roll" joint="r_hip_roll"/>
    <motor name="r_hip_pitch" joint="r_hip_pitch"/>
    <motor name="r_knee" joint="r_knee"/>
    <motor name="r_ankle_pitch" joint="r_ankle_pitch"/>
    <motor name="r_ankle_roll" joint="r_ankle_roll"/>
    <motor name="l_hip_yaw" joint="l_hip_yaw"/>
    <motor name="l_hip_roll" joint="l_hip_roll"/>
    <motor name="l_hip_pitch" joint="l_hip_pitch"/>
    <motor name="l_knee" joint="l_knee"/>
    <motor name="l_ankle_pitch" joint="l_ankle_pitch"/>
    <motor name="l_ankle_roll" joint="l_ankle_roll"/>
    <motor name="r_shoulder_pitch" joint="r_shoulder_pitch"/>
    <motor name="r_shoulder_roll" joint="r_shoulder_roll"/>
    <motor name="r_upper_arm_yaw" joint="r_upper_arm_yaw"/>
    <motor name="r_elbow" joint="r_elbow"/>
    <motor name="l_shoulder_pitch" joint="l_shoulder_pitch"/>
    <motor name="l_shoulder_roll" joint="l_shoulder_roll"/>
    <motor name="l_upper_arm_yaw" joint="l_upper_arm_yaw"/>
    <motor name="l_elbow" joint="l_elbow"/>
  </actuator>
</mujoco>
