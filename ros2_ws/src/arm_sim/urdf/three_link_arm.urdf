<?xml version="1.0"?>
<!--
  Three-link planar arm of the FOSTFPID paper (Section 3, eqs. 1-19), the model arm_sim's
  plant integrates (arm_sim/dynamics.py, paper values of config/plant.yaml):

    * massless links of length l1 = 0.8 m, l2 = 0.4 m, l3 = 0.2 m along each link's +x axis;
    * a point mass m1 = m2 = m3 = 0.1 kg at the tip of each link (the <inertial> origin is at
      the tip, at the origin of the next joint; the rotational inertia is zero; some parsers
      reject a zero inertia tensor: then use 1e-12 on the diagonal, whose effect on the dynamics
      is ~1e-10 relative);
    * three frictionless revolute joints about +z, named as the plant's /joint_states names
      them (joint1, joint2, joint3); relative angles: theta1 of link 1 from the base x axis
      (the horizontal), theta2 of link 2 from link 1, theta3 of link 3 from link 2; the zero
      configuration is the arm stretched along +x;
    * effort limit 200 N*m (the plant's torque saturation, effort_limit); no position limits
      (the lower/upper values below are +-1e3 rad only because URDF requires them for
      revolute joints; the plant has no joint stops). velocity = the plant's divergence
      threshold max_velocity (1000 rad/s).

  Gravity is not part of a URDF. The arm moves in the x-y plane of base_link with gravity along
  -y of base_link: g = (0, -9.8, 0) m/s^2 in base_link (theta1 = 0 is horizontal, theta1 =
  pi/2 points straight up). In a simulator or viewer whose world has gravity along -z (ROS
  convention, Gazebo, Pinocchio's default model.gravity), attach base_link to the world with a
  fixed joint whose origin is rpy="1.5707963267948966 0 0" (a +90 deg roll about x maps
  base_link's +y onto world +z, so world gravity -z is base_link -y), e.g.

    <link name="world"/>
    <joint name="world_to_base" type="fixed">
      <parent link="world"/>
      <child link="base_link"/>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    </joint>

  or keep base_link as the root and set the gravity vector to (0, -9.8, 0) (Pinocchio:
  model.gravity.linear = np.array([0.0, -9.8, 0.0])).

  The m3 mass study (m3 = 0.105 ... 0.125 kg) changes only the <mass> of link3.
  The visual geometry (thin cylinders along each link, small spheres at the point masses) is
  for viewers only; there is no <collision> geometry (the plant has no contacts).
-->
<robot name="three_link_arm">

  <material name="grey">
    <color rgba="0.6 0.6 0.6 1.0"/>
  </material>
  <material name="blue">
    <color rgba="0.2 0.4 0.8 1.0"/>
  </material>
  <material name="orange">
    <color rgba="0.9 0.5 0.1 1.0"/>
  </material>
  <material name="red">
    <color rgba="0.8 0.1 0.1 1.0"/>
  </material>

  <!-- Fixed base; its joint1 axis is the base_link z axis through the origin. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.06 0.06 0.04"/>
      </geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- Link 1: l1 = 0.8 m along +x, point mass m1 = 0.1 kg at its tip. -->
  <link name="link1">
    <inertial>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <!-- A URDF cylinder's axis is its local z: pitch it by +90 deg onto x, centre at l/2. -->
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.015" length="0.8"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.025"/>
      </geometry>
      <material name="red"/>
    </visual>
  </link>

  <!-- Link 2: l2 = 0.4 m along +x, point mass m2 = 0.1 kg at its tip. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.012" length="0.4"/>
      </geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.02"/>
      </geometry>
      <material name="red"/>
    </visual>
  </link>

  <!-- Link 3: l3 = 0.2 m along +x, point mass m3 = 0.1 kg at its tip (the mass study's m3). -->
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.01" length="0.2"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="red"/>
    </visual>
  </link>

  <!-- End-effector frame at the tip of link 3 (massless). -->
  <link name="tool0"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="200" velocity="1000"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="200" velocity="1000"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="200" velocity="1000"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <joint name="tool0_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool0"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>

</robot>
