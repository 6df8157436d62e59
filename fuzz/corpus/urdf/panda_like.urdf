<?xml version="1.0"?>
<!-- A Panda-like 7-joint arm with a parallel gripper, written for coilc's tests and benchmarks.
     Kinematics and joint limits as Franka Emika documents the Panda (modified DH a, d, alpha;
     the joint origins of franka_description); inertial parameters are rounded approximations
     in the spirit of published identifications, diagonal and physically consistent: good for
     testing and timing, not for identifying or controlling a real Panda. -->
<robot name="panda-like">
  <link name="panda_link0">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link0.dae"/></geometry></visual>
    <inertial><origin xyz="-0.025 0 0.03" rpy="0 0 0"/><mass value="2.9"/><inertia ixx="0.0087" ixy="0" ixz="0" iyy="0.0113" iyz="0" izz="0.0126"/></inertial>
  </link>
  <link name="panda_link1">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link1.dae"/></geometry></visual>
    <inertial><origin xyz="0.0039 0.0021 -0.0476" rpy="0 0 0"/><mass value="4.97"/><inertia ixx="0.7034" ixy="0" ixz="0" iyy="0.7066" iyz="0" izz="0.0091"/></inertial>
  </link>
  <link name="panda_link2">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link2.dae"/></geometry></visual>
    <inertial><origin xyz="-0.0031 -0.0287 0.0035" rpy="0 0 0"/><mass value="0.6469"/><inertia ixx="0.008" ixy="0" ixz="0" iyy="0.0028" iyz="0" izz="0.008"/></inertial>
  </link>
  <link name="panda_link3">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link3.dae"/></geometry></visual>
    <inertial><origin xyz="0.0275 0.0393 -0.0665" rpy="0 0 0"/><mass value="3.2286"/><inertia ixx="0.0372" ixy="0" ixz="0" iyy="0.0362" iyz="0" izz="0.0108"/></inertial>
  </link>
  <link name="panda_link4">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link4.dae"/></geometry></visual>
    <inertial><origin xyz="-0.0532 0.1044 0.0275" rpy="0 0 0"/><mass value="3.5879"/><inertia ixx="0.0259" ixy="0" ixz="0" iyy="0.0196" iyz="0" izz="0.0283"/></inertial>
  </link>
  <link name="panda_link5">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link5.dae"/></geometry></visual>
    <inertial><origin xyz="-0.012 0.0411 -0.0384" rpy="0 0 0"/><mass value="1.2259"/><inertia ixx="0.0356" ixy="0" ixz="0" iyy="0.0294" iyz="0" izz="0.0086"/></inertial>
  </link>
  <link name="panda_link6">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link6.dae"/></geometry></visual>
    <inertial><origin xyz="0.0601 -0.0141 -0.0105" rpy="0 0 0"/><mass value="1.6666"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0043" iyz="0" izz="0.0054"/></inertial>
  </link>
  <link name="panda_link7">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link7.dae"/></geometry></visual>
    <inertial><origin xyz="0.0105 -0.0043 0.0616" rpy="0 0 0"/><mass value="0.7355"/><inertia ixx="0.0126" ixy="0" ixz="0" iyy="0.0101" iyz="0" izz="0.0048"/></inertial>
  </link>
  <link name="panda_link8">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_link8.dae"/></geometry></visual>
  </link>
  <link name="panda_hand">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_hand.dae"/></geometry></visual>
    <inertial><origin xyz="0 0 0.0415" rpy="0 0 0"/><mass value="0.73"/><inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.002"/></inertial>
  </link>
  <link name="panda_leftfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_leftfinger.dae"/></geometry></visual>
    <inertial><origin xyz="0 0.0145 0.0269" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="2.4e-06" ixy="0" ixz="0" iyy="2.4e-06" iyz="0" izz="1e-06"/></inertial>
  </link>
  <link name="panda_rightfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/panda_rightfinger.dae"/></geometry></visual>
    <inertial><origin xyz="0 -0.0145 0.0269" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="2.4e-06" ixy="0" ixz="0" iyy="2.4e-06" iyz="0" izz="1e-06"/></inertial>
  </link>
  <joint name="panda_joint1" type="revolute"><parent link="panda_link0"/><child link="panda_link1"/><origin xyz="0 0 0.333" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/></joint>
  <joint name="panda_joint2" type="revolute"><parent link="panda_link1"/><child link="panda_link2"/><origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/></joint>
  <joint name="panda_joint3" type="revolute"><parent link="panda_link2"/><child link="panda_link3"/><origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/></joint>
  <joint name="panda_joint4" type="revolute"><parent link="panda_link3"/><child link="panda_link4"/><origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/></joint>
  <joint name="panda_joint5" type="revolute"><parent link="panda_link4"/><child link="panda_link5"/><origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/></joint>
  <joint name="panda_joint6" type="revolute"><parent link="panda_link5"/><child link="panda_link6"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/></joint>
  <joint name="panda_joint7" type="revolute"><parent link="panda_link6"/><child link="panda_link7"/><origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/></joint>
  <joint name="panda_joint8" type="fixed"><parent link="panda_link7"/><child link="panda_link8"/><origin xyz="0 0 0.107" rpy="0 0 0"/></joint>
  <joint name="panda_hand_joint" type="fixed"><parent link="panda_link8"/><child link="panda_hand"/><origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/></joint>
  <joint name="panda_finger_joint1" type="prismatic"><parent link="panda_hand"/><child link="panda_leftfinger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/><limit effort="20" lower="0.0" upper="0.04" velocity="0.2"/></joint>
  <joint name="panda_finger_joint2" type="prismatic"><parent link="panda_hand"/><child link="panda_rightfinger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit effort="20" lower="0.0" upper="0.04" velocity="0.2"/><mimic joint="panda_finger_joint1"/></joint>
</robot>
