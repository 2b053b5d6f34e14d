<?xml version="1.0"?>
<!-- A spatial 3-link arm (representative numbers, not an identified robot): a base yaw joint about z, a
     shoulder and an elbow whose frames are turned by rpy origins, an oblique elbow axis, links whose
     inertials are offset and turned (rpy) with full inertia tensors (products of inertia), a motor housing
     (1.5 kg) with an encoder (0.1 kg) on two fixed joints in a row, both merged into the upper arm, and a
     massless tool frame (a link without an inertial) fixed to the forearm. -->
<robot name="arm3">
  <link name="world"/>
  <link name="base_link">
    <inertial>
      <mass value="5.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <link name="turret">
    <inertial>
      <origin xyz="0.02 -0.01 0.1" rpy="0.1 -0.2 0.3"/>
      <mass value="2.0"/>
      <inertia ixx="0.03" ixy="0.002" ixz="-0.001" iyy="0.025" iyz="0.003" izz="0.02"/>
    </inertial>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.25 0.01 -0.02" rpy="0.05 0.4 -0.1"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="0.0003" iyy="0.035" iyz="-0.0004" izz="0.034"/>
    </inertial>
  </link>
  <link name="motor">
    <inertial>
      <origin xyz="0.01 0 0.02" rpy="0 1.5707963267948966 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="encoder">
    <inertial>
      <origin xyz="0 0.01 0" rpy="0.3 0.2 0.1"/>
      <mass value="0.1"/>
      <inertia ixx="2e-5" ixy="1e-6" ixz="0" iyy="3e-5" iyz="0" izz="4e-5"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <link name="forearm">
    <inertial>
      <origin xyz="0.2 -0.015 0.01" rpy="-0.3 0.1 0.2"/>
      <mass value="0.8"/>
      <inertia ixx="0.002" ixy="-0.0002" ixz="0.0001" iyy="0.012" iyz="0.0002" izz="0.0115"/>
    </inertial>
  </link>
  <joint name="fix_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.05"/>
  </joint>
  <joint name="yaw" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="3"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0.03 0 0.2" rpy="1.5707963267948966 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
    <dynamics damping="0.15"/>
  </joint>
  <joint name="motor_mount" type="fixed">
    <parent link="upper_arm"/>
    <child link="motor"/>
    <origin xyz="0.45 0.02 0.03" rpy="0.2 -0.1 0.5"/>
  </joint>
  <joint name="encoder_mount" type="fixed">
    <parent link="motor"/>
    <child link="encoder"/>
    <origin xyz="0 0 0.04" rpy="0 -0.4 0"/>
  </joint>
  <joint name="tool_flange" type="fixed">
    <parent link="forearm"/>
    <child link="tool0"/>
    <origin xyz="0.4 0 0" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.5 0 0" rpy="0 0 -0.3"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="3"/>
    <dynamics damping="0.1"/>
  </joint>
</robot>
