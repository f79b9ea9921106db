<!--
  ANYmal C for MuJoCo, written for this project from the numbers in
  shared/reference/anymal_c_facts.md (ANYbotics anymal_c_simple_description, BSD-3-Clause).
  Every body frame sits at its joint anchor with base-aligned axes at q = 0, so positions below
  are (anchor or centre in base frame) - (parent anchor). Collision geoms collide only with the
  ground (contype 1 / conaffinity 0 on the robot, contype 0 / conaffinity 1 on the ground), so
  self-collision is off; the Menagerie-style exclusions are kept for users who turn it on.
  Actuators are <general> with unit gain: torque mode by default. PD-in-MuJoCo mode is set at
  run time by anymal_sim.model.set_actuator_mode (kp, kd), never by editing this file.
-->
<mujoco model="anymal_c">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <joint damping="1" frictionloss="0.1" armature="0.05"/>
    <general gaintype="fixed" biastype="affine" gainprm="1" biasprm="0 0 0" forcerange="-80 80" forcelimited="true" ctrllimited="false"/>
    <geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" rgba="0.55 0.55 0.6 1"/>
    <default class="haa"><joint/></default>
    <default class="hfe"><joint range="-9.42478 9.42478"/></default>
    <default class="kfe"><joint range="-9.42478 9.42478"/></default>
    <default class="base_collision"><geom rgba="0.8 0.45 0.1 1"/></default>
    <default class="hip_collision"><geom rgba="0.2 0.2 0.2 1"/></default>
    <default class="thigh_collision"><geom rgba="0.8 0.45 0.1 1"/></default>
    <default class="shank_collision"><geom rgba="0.2 0.2 0.2 1"/></default>
    <default class="foot">
      <geom type="sphere" size="0.03" priority="0" solimp="0.9 0.95 0.001" rgba="0.1 0.1 0.1 1"/>
    </default>
    <site group="5" rgba="1 0 0 0.3"/>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.6">
      <freejoint name="root"/>
      <inertial pos="0.0025 0 0.0502071" mass="19.2035" fullinertia="0.217374 0.639559 0.624031 0 0 0"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <geom name="base_geom0" class="base_collision" type="box" size="0.29 0.07 0.09" pos="0 0 0" xyaxes="1 0 0 0 1 0"/>
      <geom name="base_geom1" class="base_collision" type="cylinder" size="0.09 0.0725" pos="0.2175 0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom2" class="base_collision" type="cylinder" size="0.09 0.0725" pos="-0.2175 0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom3" class="base_collision" type="cylinder" size="0.09 0.0725" pos="0.2175 -0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom4" class="base_collision" type="cylinder" size="0.09 0.0725" pos="-0.2175 -0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom5" class="base_collision" type="box" size="0.055 0.07 0.09" pos="0.4695 0 0" xyaxes="1 0 0 0 1 0"/>
      <geom name="base_geom6" class="base_collision" type="cylinder" size="0.09 0.055" pos="0.4695 0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom7" class="base_collision" type="cylinder" size="0.09 0.055" pos="0.4695 -0.07 0" zaxis="1 0 0"/>
      <geom name="base_geom8" class="base_collision" type="box" size="0.055 0.07 0.09" pos="-0.4695 0 0" xyaxes="-1 0 0 0 -1 0"/>
      <geom name="base_geom9" class="base_collision" type="cylinder" size="0.09 0.055" pos="-0.4695 -0.07 0" zaxis="-1 0 0"/>
      <geom name="base_geom10" class="base_collision" type="cylinder" size="0.09 0.055" pos="-0.4695 0.07 0" zaxis="-1 0 0"/>
      <geom name="base_geom11" class="base_collision" type="cylinder" size="0.07 0.06" pos="-0.364 0 0.1335" zaxis="0 0 1"/>
      <body name="LF_HIP" pos="0.2999 0.104 0">
        <joint name="LF_HAA" class="haa" axis="1 0 0" range="-0.72 0.49"/>
        <inertial pos="0.056661 0.017394 -0.000460841" mass="2.781" fullinertia="0.00329553 0.0049383 0.00583295 -4.45346e-05 -9.79127e-05 0.000135809"/>
        <geom name="LF_HIP_geom0" class="hip_collision" type="cylinder" size="0.05 0.07" pos="0.0599 0.01381 0" zaxis="0 1 0"/>
        <body name="LF_THIGH" pos="0.0599 0.08381 0">
          <joint name="LF_HFE" class="hfe" axis="0 1 0"/>
          <inertial pos="-4.6e-05 0.030815 -0.245696" mass="3.071" fullinertia="0.029904 0.0295638 0.00486108 -4.42919e-05 -9.448e-05 0.00414243"/>
          <geom name="LF_THIGH_geom0" class="thigh_collision" type="cylinder" size="0.065 0.04" pos="0 0.04 0" zaxis="0 -1 0"/>
          <geom name="LF_THIGH_geom1" class="thigh_collision" type="box" size="0.0375 0.03 0.141314" pos="0 0.03 -0.141314" xyaxes="1 0 0 0 1 0"/>
          <geom name="LF_THIGH_geom2" class="thigh_collision" type="cylinder" size="0.05 0.07" pos="0 0.0303 -0.285" zaxis="0 1 0"/>
          <body name="LF_SHANK" pos="0 0.1003 -0.285">
            <joint name="LF_KFE" class="kfe" axis="0 1 0"/>
            <inertial pos="0.061253 0.005462 -0.08066" mass="0.58842" fullinertia="0.00881038 0.0101611 0.00154978 5.35713e-05 0.00181935 -2.26604e-05"/>
            <geom name="LF_SHANK_geom0" class="shank_collision" type="cylinder" size="0.06 0.02" pos="0 0.02 0" zaxis="0 -1 0"/>
            <geom name="LF_SHANK_geom1" class="shank_collision" type="box" size="0.057499 0.03375 0.02" pos="0.057499 0.02 0" xyaxes="1 0 0 0 0 1"/>
            <geom name="LF_SHANK_geom2" class="shank_collision" type="cylinder" size="0.0175 0.141252" pos="0.08795 0.01305 -0.168985" zaxis="0 0 1"/>
            <geom name="LF_FOOT" class="foot" pos="0.08795 0.01305 -0.31547"/>
            <site name="LF_FOOT" pos="0.08795 0.01305 -0.31547" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="RF_HIP" pos="0.2999 -0.104 0">
        <joint name="RF_HAA" class="haa" axis="1 0 0" range="-0.49 0.72"/>
        <inertial pos="0.056763 -0.017394 -0.000460841" mass="2.781" fullinertia="0.00329553 0.00494012 0.00583477 -4.50297e-05 0.000100004 -0.000135809"/>
        <geom name="RF_HIP_geom0" class="hip_collision" type="cylinder" size="0.05 0.07" pos="0.0599 -0.01381 0" zaxis="0 -1 0"/>
        <body name="RF_THIGH" pos="0.0599 -0.08381 0">
          <joint name="RF_HFE" class="hfe" axis="0 1 0"/>
          <inertial pos="4.6e-05 -0.030815 -0.245696" mass="3.071" fullinertia="0.029904 0.0295638 0.00486108 -4.43959e-05 0.000114794 -0.00414243"/>
          <geom name="RF_THIGH_geom0" class="thigh_collision" type="cylinder" size="0.065 0.04" pos="0 -0.04 0" zaxis="0 -1 0"/>
          <geom name="RF_THIGH_geom1" class="thigh_collision" type="box" size="0.0375 0.03 0.141314" pos="0 -0.03 -0.141314" xyaxes="1 0 0 0 1 0"/>
          <geom name="RF_THIGH_geom2" class="thigh_collision" type="cylinder" size="0.05 0.07" pos="0 -0.0303 -0.285" zaxis="0 1 0"/>
          <body name="RF_SHANK" pos="0 -0.1003 -0.285">
            <joint name="RF_KFE" class="kfe" axis="0 1 0"/>
            <inertial pos="0.061253 -0.005462 -0.08066" mass="0.58842" fullinertia="0.00881038 0.0101611 0.00154978 -5.35713e-05 0.00181935 2.26604e-05"/>
            <geom name="RF_SHANK_geom0" class="shank_collision" type="cylinder" size="0.06 0.02" pos="0 -0.02 0" zaxis="0 -1 0"/>
            <geom name="RF_SHANK_geom1" class="shank_collision" type="box" size="0.057499 0.03375 0.02" pos="0.057499 -0.02 0" xyaxes="1 0 0 0 0 1"/>
            <geom name="RF_SHANK_geom2" class="shank_collision" type="cylinder" size="0.0175 0.141252" pos="0.08795 -0.01305 -0.168985" zaxis="0 0 1"/>
            <geom name="RF_FOOT" class="foot" pos="0.08795 -0.01305 -0.31547"/>
            <site name="RF_FOOT" pos="0.08795 -0.01305 -0.31547" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="LH_HIP" pos="-0.2999 0.104 0">
        <joint name="LH_HAA" class="haa" axis="1 0 0" range="-0.72 0.49"/>
        <inertial pos="-0.056763 0.017394 -0.000460841" mass="2.781" fullinertia="0.00329553 0.00494012 0.00583477 -4.50297e-05 -0.000100004 0.000135809"/>
        <geom name="LH_HIP_geom0" class="hip_collision" type="cylinder" size="0.05 0.07" pos="-0.0599 0.01381 0" zaxis="0 1 0"/>
        <body name="LH_THIGH" pos="-0.0599 0.08381 0">
          <joint name="LH_HFE" class="hfe" axis="0 1 0"/>
          <inertial pos="-4.6e-05 0.030815 -0.245696" mass="3.071" fullinertia="0.029904 0.0295638 0.00486108 -4.43959e-05 -0.000114794 0.00414243"/>
          <geom name="LH_THIGH_geom0" class="thigh_collision" type="cylinder" size="0.065 0.04" pos="0 0.04 0" zaxis="0 -1 0"/>
          <geom name="LH_THIGH_geom1" class="thigh_collision" type="box" size="0.0375 0.03 0.141314" pos="0 0.03 -0.141314" xyaxes="1 0 0 0 1 0"/>
          <geom name="LH_THIGH_geom2" class="thigh_collision" type="cylinder" size="0.05 0.07" pos="0 0.0303 -0.285" zaxis="0 1 0"/>
          <body name="LH_SHANK" pos="0 0.1003 -0.285">
            <joint name="LH_KFE" class="kfe" axis="0 1 0"/>
            <inertial pos="-0.061253 0.005462 -0.08066" mass="0.58842" fullinertia="0.00881038 0.0101611 0.00154978 -5.35713e-05 -0.00181935 -2.26604e-05"/>
            <geom name="LH_SHANK_geom0" class="shank_collision" type="cylinder" size="0.06 0.02" pos="0 0.02 0" zaxis="0 -1 0"/>
            <geom name="LH_SHANK_geom1" class="shank_collision" type="box" size="0.057499 0.03375 0.02" pos="-0.057499 0.02 0" xyaxes="1 0 0 0 0 1"/>
            <geom name="LH_SHANK_geom2" class="shank_collision" type="cylinder" size="0.0175 0.141252" pos="-0.08795 0.01305 -0.168985" zaxis="0 0 1"/>
            <geom name="LH_FOOT" class="foot" pos="-0.08795 0.01305 -0.31547"/>
            <site name="LH_FOOT" pos="-0.08795 0.01305 -0.31547" size="0.035"/>
          </body>
        </body>
      </body>
      <body name="RH_HIP" pos="-0.2999 -0.104 0">
        <joint name="RH_HAA" class="haa" axis="1 0 0" range="-0.49 0.72"/>
        <inertial pos="-0.056661 -0.017394 -0.000460841" mass="2.781" fullinertia="0.00329553 0.0049383 0.00583295 -4.45346e-05 9.79127e-05 -0.000135809"/>
        <geom name="RH_HIP_geom0" class="hip_collision" type="cylinder" size="0.05 0.07" pos="-0.0599 -0.01381 0" zaxis="0 -1 0"/>
        <body name="RH_THIGH" pos="-0.0599 -0.08381 0">
          <joint name="RH_HFE" class="hfe" axis="0 1 0"/>
          <inertial pos="4.6e-05 -0.030815 -0.245696" mass="3.071" fullinertia="0.029904 0.0295638 0.00486108 -4.42919e-05 9.448e-05 -0.00414243"/>
          <geom name="RH_THIGH_geom0" class="thigh_collision" type="cylinder" size="0.065 0.04" pos="0 -0.04 0" zaxis="0 -1 0"/>
          <geom name="RH_THIGH_geom1" class="thigh_collision" type="box" size="0.0375 0.03 0.141314" pos="0 -0.03 -0.141314" xyaxes="1 0 0 0 1 0"/>
          <geom name="RH_THIGH_geom2" class="thigh_collision" type="cylinder" size="0.05 0.07" pos="0 -0.0303 -0.285" zaxis="0 1 0"/>
          <body name="RH_SHANK" pos="0 -0.1003 -0.285">
            <joint name="RH_KFE" class="kfe" axis="0 1 0"/>
            <inertial pos="-0.061253 -0.005462 -0.08066" mass="0.58842" fullinertia="0.00881038 0.0101611 0.00154978 5.35713e-05 -0.00181935 2.26604e-05"/>
            <geom name="RH_SHANK_geom0" class="shank_collision" type="cylinder" size="0.06 0.02" pos="0 -0.02 0" zaxis="0 -1 0"/>
            <geom name="RH_SHANK_geom1" class="shank_collision" type="box" size="0.057499 0.03375 0.02" pos="-0.057499 -0.02 0" xyaxes="1 0 0 0 0 1"/>
            <geom name="RH_SHANK_geom2" class="shank_collision" type="cylinder" size="0.0175 0.141252" pos="-0.08795 -0.01305 -0.168985" zaxis="0 0 1"/>
            <geom name="RH_FOOT" class="foot" pos="-0.08795 -0.01305 -0.31547"/>
            <site name="RH_FOOT" pos="-0.08795 -0.01305 -0.31547" size="0.035"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="base" body2="LF_THIGH"/>
    <exclude body1="base" body2="RF_THIGH"/>
    <exclude body1="base" body2="LH_THIGH"/>
    <exclude body1="base" body2="RH_THIGH"/>
    <exclude body1="LF_SHANK" body2="RF_SHANK"/>
    <exclude body1="LF_SHANK" body2="LH_SHANK"/>
    <exclude body1="LF_SHANK" body2="RH_SHANK"/>
    <exclude body1="RF_SHANK" body2="LH_SHANK"/>
    <exclude body1="RF_SHANK" body2="RH_SHANK"/>
    <exclude body1="LH_SHANK" body2="RH_SHANK"/>
  </contact>

  <!-- Order = project joint order: LF, RF, LH, RH x (HAA, HFE, KFE). -->
  <actuator>
    <general name="LF_HAA" joint="LF_HAA"/>
    <general name="LF_HFE" joint="LF_HFE"/>
    <general name="LF_KFE" joint="LF_KFE"/>
    <general name="RF_HAA" joint="RF_HAA"/>
    <general name="RF_HFE" joint="RF_HFE"/>
    <general name="RF_KFE" joint="RF_KFE"/>
    <general name="LH_HAA" joint="LH_HAA"/>
    <general name="LH_HFE" joint="LH_HFE"/>
    <general name="LH_KFE" joint="LH_KFE"/>
    <general name="RH_HAA" joint="RH_HAA"/>
    <general name="RH_HFE" joint="RH_HFE"/>
    <general name="RH_KFE" joint="RH_KFE"/>
  </actuator>

  <!-- Sensor order and sizes are read by name in anymal_sim.sensors; never by index. -->
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <velocimeter name="base_lin_vel" site="imu"/>
    <actuatorfrc name="tau_LF_HAA" actuator="LF_HAA"/>
    <actuatorfrc name="tau_LF_HFE" actuator="LF_HFE"/>
    <actuatorfrc name="tau_LF_KFE" actuator="LF_KFE"/>
    <actuatorfrc name="tau_RF_HAA" actuator="RF_HAA"/>
    <actuatorfrc name="tau_RF_HFE" actuator="RF_HFE"/>
    <actuatorfrc name="tau_RF_KFE" actuator="RF_KFE"/>
    <actuatorfrc name="tau_LH_HAA" actuator="LH_HAA"/>
    <actuatorfrc name="tau_LH_HFE" actuator="LH_HFE"/>
    <actuatorfrc name="tau_LH_KFE" actuator="LH_KFE"/>
    <actuatorfrc name="tau_RH_HAA" actuator="RH_HAA"/>
    <actuatorfrc name="tau_RH_HFE" actuator="RH_HFE"/>
    <actuatorfrc name="tau_RH_KFE" actuator="RH_KFE"/>
    <touch name="force_LF_FOOT" site="LF_FOOT"/>
    <touch name="force_RF_FOOT" site="RF_FOOT"/>
    <touch name="force_LH_FOOT" site="LH_FOOT"/>
    <touch name="force_RH_FOOT" site="RH_FOOT"/>
    <framelinvel name="vel_LF_FOOT" objtype="site" objname="LF_FOOT"/>
    <framelinvel name="vel_RF_FOOT" objtype="site" objname="RF_FOOT"/>
    <framelinvel name="vel_LH_FOOT" objtype="site" objname="LH_FOOT"/>
    <framelinvel name="vel_RH_FOOT" objtype="site" objname="RH_FOOT"/>
    <contact name="contact_base" body1="base" data="found"/>
    <contact name="contact_LF_THIGH" body1="LF_THIGH" data="found"/>
    <contact name="contact_RF_THIGH" body1="RF_THIGH" data="found"/>
    <contact name="contact_LH_THIGH" body1="LH_THIGH" data="found"/>
    <contact name="contact_RH_THIGH" body1="RH_THIGH" data="found"/>
  </sensor>
</mujoco>

