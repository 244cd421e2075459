<?xml version="1.0"?>
<!--
  Two-link horizontal planar arm of Sakata, Fujimoto, Maruta, Section 6, Table 1:
  l1 = l2 = 1 m, m1 = m2 = 1 kg, r1 = r2 = 1/2 m (joint to centre of mass),
  J1 = J2 = 1/12 kg m^2 (about the centre of mass, axis z), friction nu = 1/2 N m s/rad.
  Visual geometry only (cylinders, box, sphere): it does not enter the dynamics.
  Both joints turn about z and gravity acts along -z, so g(q) = 0 by geometry.
  Pinocchio's M(q) for this file equals the paper's closed form
  M = [[M1 + M2 + 2 M3 cos q2, M2 + M3 cos q2], [M2 + M3 cos q2, M2]],
  M1 = 4/3, M2 = 1/3, M3 = 1/2 (tested in tests/test_model.py).
-->
<robot name="planar_2dof">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="base_grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="link1">
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="1.0"/></geometry>
      <material name="link1_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint_grey"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.08333333333333333" iyz="0" izz="0.08333333333333333"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="link2">
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="1.0"/></geometry>
      <material name="link2_orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint_grey"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.08333333333333333" iyz="0" izz="0.08333333333333333"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip">
    <visual>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="tip_red"><color rgba="0.8 0.1 0.1 1"/></material>
    </visual>
  </link>
</robot>
