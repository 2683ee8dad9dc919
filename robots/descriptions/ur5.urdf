<?xml version="1.0"?>
<!--
  Universal Robots UR5 (CB3), kinematics only: the six revolute joints (origins, axes, limits)
  and the frames flange and tool0. No meshes, no inertias.

  Written for this repository from Universal Robots' published standard Denavit-Hartenberg
  parameters of the UR5 (universal-robots.com, "DH parameters for calculations of kinematics
  and dynamics"): d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465,
  d6 = 0.0823 (metres), alpha = [pi/2, 0, 0, pi/2, -pi/2, 0], in the layout of ur_description
  (github.com/ros-industrial/universal_robot and UniversalRobots/Universal_Robots_ROS2_Description,
  BSD-3-Clause), not copied from its files: joint k turns about its own z axis and sits at
  Tx(a_(k-1)) Rx(alpha_(k-1)) Tz(d_k) in its parent's frame; base_link is the DH base frame turned
  by pi about z, as in ur_description (so x = 0 stretches the arm along +x of base_link); tool0
  is the DH frame 6 (z out of the flange), flange the same point with x out of the flange.
  Position limits +-2 pi as in ur_description; velocity (rad/s) and effort (N m) limits as
  ur_description states them for the UR5 (the workbench reads only the position limits).
  Lengths in metres, angles in radians; pi = 3.141592653589793. tests/test_robots.py holds the
  tool0 pose to the DH chain written out in NumPy.
-->
<robot name="ur5">
  <link name="base_link"/>
  <link name="base_link_inertia"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_1_link"/>
  <link name="wrist_2_link"/>
  <link name="wrist_3_link"/>
  <link name="flange"/>
  <link name="tool0"/>

  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.15" effort="150"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.15" effort="150"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.15" effort="150"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0.10915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.2" effort="28"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.09465 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.2" effort="28"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.2" effort="28"/>
  </joint>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/>
  </joint>
</robot>
