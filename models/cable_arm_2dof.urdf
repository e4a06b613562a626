<?xml version="1.0"?>
<!--
  Planar 2-link cable-driven arm of docs/model.md (the paper's link model (2) is taken from its
  reference [38], whose numbers it does not print; this arm stands in for it).

  * Both joints revolute about +z; the arm moves in the x-y plane, gravity along -y is set by
    the code (drake_cable_arm.plant.arm_model), not by this file.
  * q = 0 puts both links along +x; q2 is relative to link 1.
  * Link inertias are uniform rods about their centre of mass: Izz = m l^2 / 12.
    Ixx, Iyy are a thin rod's (Ixx ~ 0, Iyy = Izz); they play no part in planar motion.
  * The transmissions mark which joints the cables drive. The cable torque tau_s enters the
    MultibodyPlant through applied_generalized_force, which Drake does not clamp, so the
    effort limits below are documentation of the motors only and never limit the simulation.
  * Joint friction is not modelled here (MultibodyPlant ignores URDF friction): see
    drake_cable_arm.plant.motor_cable.
  * Visual geometry (no collision geometry: nothing here collides): links as boxes, the two
    motors at the base, joint 2's cable as two thin strands along link 1; Drake draws it only
    where the plant has a SceneGraph (drake_cable_arm.reporting.animation).
  * Every link that is a joint's child carries an explicit <inertial>, zero where massless
    (base, tip): a tool that defaults a missing one (PyBullet: 1 kg) would get gravity wrong.
  * The frame "tip" (a massless link fixed at the end of link 2) is where the optional payload
    of experiment two is welded (drake_cable_arm.plant.arm_model.AddArmModel(payload_mass=...)).
-->
<robot name="cable_arm_2dof">
  <link name="world"/>
  <link name="base">
    <inertial>
      <!-- massless: an explicit zero, so that no tool gives it a default mass -->
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <!-- The base plate behind the plane of motion and the two motors on it (both motors sit at
         the base; motor 2 drives joint 2 through the cable along link 1). -->
    <visual name="base_plate">
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.02"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
    <visual name="motor1">
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.05"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
    <visual name="motor2">
      <origin xyz="0 -0.06 -0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.05"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
    <visual name="motor2_cable">
      <!-- motor 2's cable from its pulley up to the idler on the joint-1 axis -->
      <origin xyz="0 -0.03 -0.012" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0015" length="0.06"/></geometry>
      <material name="cable"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="0.01875" iyz="0" izz="0.01875"/>
    </inertial>
    <visual name="link1">
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.04 0.02"/></geometry>
      <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
    </visual>
    <visual name="joint1_pulley">
      <origin xyz="0 0 -0.012" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.006"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
    <visual name="joint2_pulley">
      <origin xyz="0.30 0 -0.012" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.006"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
    <visual name="cable_upper">
      <!-- joint 2's cable, both strands along link 1 from the base idler to the elbow -->
      <origin xyz="0.15 0.02 -0.012" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0015" length="0.30"/></geometry>
      <material name="cable"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
    <visual name="cable_lower">
      <origin xyz="0.15 -0.02 -0.012" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0015" length="0.30"/></geometry>
      <material name="cable"><color rgba="0.85 0.45 0.1 1"/></material>
    </visual>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e6" velocity="1e6"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="0.00625" iyz="0" izz="0.00625"/>
    </inertial>
    <visual name="link2">
      <origin xyz="0.125 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.25 0.03 0.02"/></geometry>
      <material name="link"><color rgba="0.25 0.45 0.75 1"/></material>
    </visual>
    <visual name="elbow">
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.04"/></geometry>
      <material name="aluminium"><color rgba="0.72 0.74 0.78 1"/></material>
    </visual>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e6" velocity="1e6"/>
  </joint>

  <link name="tip">
    <inertial>
      <!-- massless: an explicit zero, so that no tool gives it a default mass -->
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual name="tip">
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>
    </visual>
  </link>
  <joint name="tip_weld" type="fixed">
    <parent link="link2"/>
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
</robot>
