<?xml version="1.0"?>
<!-- A tree (not a chain): a yawing hub carrying two branches, a pendulum with a second pendulum below it,
     and a slider on an oblique prismatic joint turned by an rpy origin (a mass sliding along a rotating
     arm).  Representative numbers; for the comparison with an independent rigid-body library. -->
<robot name="tree">
  <link name="world"/>
  <link name="hub">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="1.2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <link name="pend_a">
    <inertial>
      <origin xyz="0 0.01 -0.3" rpy="0.1 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.004" ixy="0.0001" ixz="0" iyy="0.0041" iyz="0.0002" izz="0.0003"/>
    </inertial>
  </link>
  <link name="pend_c">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="slider">
    <inertial>
      <origin xyz="0.02 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0002" ixy="0" ixz="0.00005" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="ground" type="fixed">
    <parent link="world"/>
    <child link="hub"/>
  </joint>
  <joint name="hub_pin" type="revolute">
    <parent link="hub"/>
    <child link="pend_a"/>
    <origin xyz="0.1 0 0.1" rpy="0 0 0.4"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="5" velocity="10"/>
    <dynamics damping="0.02"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="hub"/>
    <child link="slider"/>
    <origin xyz="-0.1 0.05 0.1" rpy="0.3 0.2 -0.5"/>
    <axis xyz="1 1 0"/>
    <limit lower="-0.2" upper="0.2" effort="10" velocity="1"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="knee" type="continuous">
    <parent link="pend_a"/>
    <child link="pend_c"/>
    <origin xyz="0 0 -0.6"/>
    <axis xyz="0.6 0.8 0"/>
  </joint>
</robot>
