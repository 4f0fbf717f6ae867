<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820 with a Schunk WSG-50 parallel gripper, flipopt's own description.
  Joint origins and axes as in pybullet_data's kuka_iiwa/model.urdf and Drake's iiwa 14 (zero is
  straight up); position and velocity limits are KUKA's published ones (README.md in this folder);
  acceleration and jerk limits are in limits.toml. Collision and visual geometry are primitives.
  Inertias: plausible values after Drake's iiwa 14 description, not measured.
-->
<robot name="iiwa14_wsg50">
  <material name="orange"><color rgba="1.0 0.42 0.04 1"/></material>
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>

  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.1 0 0.07" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.1575"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.1575"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2025"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2025"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/>
      <mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.0304" iyz="0" izz="0.011"/>
    </inertial>
    <visual>
      <origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2045"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2045"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453292519943295" effort="176"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2155"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2155"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.3089969389957472" effort="176"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0164" iyz="0" izz="0.006"/>
    </inertial>
    <visual>
      <origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1845"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1845"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.2689280275926285" effort="110"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.0006 0.0004" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.045"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.045"/></geometry>
    </collision>
  </link>

  <!-- The flange: 0.045 m along link 7's z, axes as link 7's. The WSG-50 body is mounted on it. -->
  <joint name="flange_joint" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0.036" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.036" rpy="0 0 0"/>
      <geometry><box size="0.05 0.146 0.072"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.036" rpy="0 0 0"/>
      <geometry><box size="0.05 0.146 0.072"/></geometry>
    </collision>
  </link>

  <!-- WSG-50 fingers: prismatic along the flange's y axis, 0 to 0.055 m each. The finger frame's
       origin lies on its pad surface, so the gap between the pads is q_left + q_right. Drive them
       coupled: the right finger mimics the left (PyBullet and Pinocchio ignore <mimic>; the
       harness ties them with a gear constraint). -->
  <joint name="wsg_finger_left_joint" type="prismatic">
    <parent link="flange"/>
    <child link="wsg_finger_left"/>
    <origin xyz="0 0 0.072" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.055" velocity="0.42" effort="80"/>
  </joint>
  <link name="wsg_finger_left">
    <inertial>
      <origin xyz="0 0.01 0.055" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5.2e-05" ixy="0" ixz="0" iyy="5.2e-05" iyz="0" izz="3.3e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0.01 0.055" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.01 0.055" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.11"/></geometry>
    </collision>
  </link>

  <joint name="wsg_finger_right_joint" type="prismatic">
    <parent link="flange"/>
    <child link="wsg_finger_right"/>
    <origin xyz="0 0 0.072" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.055" velocity="0.42" effort="80"/>
    <mimic joint="wsg_finger_left_joint" multiplier="1" offset="0"/>
  </joint>
  <link name="wsg_finger_right">
    <inertial>
      <origin xyz="0 -0.01 0.055" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5.2e-05" ixy="0" ixz="0" iyy="5.2e-05" iyz="0" izz="3.3e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.01 0.055" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.01 0.055" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.11"/></geometry>
    </collision>
  </link>

  <!-- The tool centre point: midway between the pads, at the middle of their 0.054 m contact
       region (0.056-0.110 m along the fingers); 0.2 m along link 7's z. Axes as link 7's:
       z is the approach direction, y the closing direction. -->
  <joint name="tcp_joint" type="fixed">
    <parent link="flange"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.155" rpy="0 0 0"/>
  </joint>
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
</robot>
