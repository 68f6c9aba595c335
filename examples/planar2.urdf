<?xml version="1.0"?>
<!-- The paper's planar 2-link arm (Section V) as a URDF, for Pinocchio.
     The arm moves in the x-z plane (joint axes -y, so positive angles lift it against gravity
     along -z). Masses, centres and inertias reproduce the paper's p1..p5 exactly with
     l1 = l2 = 0.6 m and g = 9.8 m/s^2:
       link 1: m1 = 5.2 kg, lc1 = 0.3 m, I1 = 0.03 kg m^2 (about the joint axis, at the centre)
       link 2: m2 = 1.2 kg, lc2 = 0.5 m, I2 = 0.13 kg m^2
       p1 = m2 l1 lc2 = 0.36, p2 = m2 lc2^2 + I2 = 0.43, p3 = m1 lc1^2 + m2 l1^2 + I1 = 0.93,
       p4 = (m1 lc1 + m2 l1) g = 22.344, p5 = m2 lc2 g = 5.88
     Joint damping 1 N m s/rad = Fd = diag(p6, p7).
     Use with [robot] task = "planar", axes = "xz", gravity = [0, 0, -9.8]. -->
<robot name="planar2">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="5.2"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.13" iyz="0" izz="0.13"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="0" velocity="100"/>
    <dynamics damping="1.0" friction="0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="0" velocity="100"/>
    <dynamics damping="1.0" friction="0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
</robot>
