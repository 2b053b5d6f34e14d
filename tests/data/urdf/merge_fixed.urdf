<?xml version="1.0"?>
<!-- A double pendulum whose first link carries a weight on a fixed joint (offset and turned a quarter
     turn about z); the elbow hangs from the weight's frame.  merge_lumped.urdf is the same robot with the
     weight lumped into the first link by hand. -->
<robot name="merge_test">
  <link name="world"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="2"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.07"/>
    </inertial>
  </link>
  <link name="weight">
    <inertial>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.4"/>
      <mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="q1" type="continuous">
    <parent link="world"/>
    <child link="link1"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="weight_mount" type="fixed">
    <parent link="link1"/>
    <child link="weight"/>
    <origin xyz="0.1 0 -1" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="q2" type="continuous">
    <parent link="weight"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.2"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
