<?xml version="1.0"?>
<!--
  Spatial 3-joint cable-driven arm: base yaw, shoulder pitch, elbow pitch, after the first axes
  of the paper's Polaris-I robot (docs/model.md, "The 3-joint arm").

  Where the numbers come from:
  * Upper arm 2.5 kg and forearm 1.2 kg are the masses the paper gives for Polaris-I's last two
    links; their lengths 0.30 m and 0.25 m and centres of mass at mid-length are those of the
    planar arm of cable_arm_2dof.urdf, so that the two arms share their distal links.
  * The paper gives no number for the base stage. The turret is taken as a 3.0 kg solid cylinder
    of radius 0.06 m and height 0.12 m (the shoulder sits on top of
    it), heavier than the upper arm as a base stage that carries the shoulder's cable pulleys
    would be.
  * Every link is a solid cylinder about its centre of mass: along its axis I = m r^2 / 2,
    across it I = m (3 r^2 + l^2) / 12; radii 0.06 m (turret), 0.03 m (upper arm) and
    0.025 m (forearm). No inertia is near zero, so no spatial mode is needlessly stiff.

  Frames: the robot is written z-up (joint1 yaws about base z). The code sets gravity along
  world -y (drake_cable_arm.plant.arm_model.AddArmModel), so the weld to the world turns base z
  onto world +y (roll -90 deg). q = 0: the upper arm and forearm point along base +x
  (horizontal); joint2 and joint3 turn about base -y, so positive q2, q3 raise the arm; q3 is
  relative to the upper arm.

  Visual geometry only (nothing collides): cylinders for the links, the three motors on the
  base plate, joint 3's cable as two strands along the upper arm. Every link that is a
  joint's child carries an explicit <inertial>, zero where massless (base, tip).

  The transmissions mark the cable-driven joints. The cable torque enters the MultibodyPlant
  through applied_generalized_force, which Drake does not clamp: the effort limits below never
  limit the simulation. MultibodyPlant ignores URDF joint friction; the package models it
  (drake_cable_arm.plant.motor_cable). The frame "tip" at the end of the forearm is where an
  optional payload is welded (AddArmModel(payload_mass=...)).
-->
<robot name="cable_arm_3dof">
  <link name="world"/>
  <link name="base">
    <inertial>
      <!-- massless: an explicit zero, so that no tool gives it a default mass -->
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <!-- The base plate and the three motors on it, around the turret (all motors at the base;
         the cables run up through the turret). -->
    <visual name="base_plate">
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.14" length="0.02"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
    <visual name="motor1">
      <origin xyz="-0.10 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
    <visual name="motor2">
      <origin xyz="0.05 0.087 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.06"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
    <visual name="motor3">
      <origin xyz="0.05 -0.087 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.06"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0063" ixy="0" ixz="0" iyy="0.0063" iyz="0" izz="0.0054"/>
    </inertial>
    <visual name="turret">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="turret"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e6" velocity="1e6"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.001125" ixy="0" ixz="0" iyy="0.0193125" iyz="0" izz="0.0193125"/>
    </inertial>
    <visual name="upper_arm">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.30"/></geometry>
      <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
    </visual>
    <visual name="shoulder">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
    <visual name="cable_upper">
      <!-- joint 3's cable, both strands along the upper arm from the shoulder to the elbow -->
      <origin xyz="0.15 0 0.036" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0015" length="0.30"/></geometry>
      <material name="cable"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <visual name="cable_lower">
      <origin xyz="0.15 0 -0.036" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0015" length="0.30"/></geometry>
      <material name="cable"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.000375" ixy="0" ixz="0" iyy="0.0064375" iyz="0" izz="0.0064375"/>
    </inertial>
    <visual name="forearm">
      <origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.25"/></geometry>
      <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
    </visual>
    <visual name="elbow">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.036" length="0.07"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
  </link>
  <joint name="joint3" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6"/>
  </joint>

  <link name="tip">
    <inertial>
      <!-- massless: an explicit zero, so that no tool gives it a default mass -->
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual name="tip">
      <geometry><sphere radius="0.03"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
  </link>
  <joint name="tip_weld" type="fixed">
    <parent link="forearm"/>
    <child link="tip"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>

  <transmission type="SimpleTransmission" name="joint1_cable">
    <actuator name="motor1"/>
    <joint name="joint1"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="joint2_cable">
    <actuator name="motor2"/>
    <joint name="joint2"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="joint3_cable">
    <actuator name="motor3"/>
    <joint name="joint3"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
</robot>
