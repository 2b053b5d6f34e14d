<?xml version="1.0"?>
<!-- The Acrobot with Drake's numbers (Drake's examples/acrobot/Acrobot.urdf; Spong 1995): two links hanging
     down along -z at q = 0, both joints about the y axis, m1 = m2 = 1 kg, l1 = 1 m, lc1 = 0.5 m, lc2 = 1 m,
     I1 = 0.083 and I2 = 0.33 kg m^2 about the centre of mass (the y axis), viscous damping 0.1 N m s on
     both joints.  Written as tools ship it: a world link welded to the base by a fixed joint without an
     origin, a transmission, gazebo and frame tags, visuals with meshes and materials; lmict reads only the
     links' inertials and the joints. -->
<robot xmlns="https://drake.mit.edu" name="Acrobot">
  <material name="green">
    <color rgba="0 1 0 1"/>
  </material>

  <link name="world"/>

  <link name="base_link">
    <visual>
      <geometry>
        <box size="0.2 0.2 0.2"/>
      </geometry>
      <material name="green"/>
    </visual>
    <collision name="base_link_collision">
      <geometry>
        <box size="0.2 0.2 0.2"/>
      </geometry>
    </collision>
  </link>

  <link name="upper_link">
    <inertial>
      <origin xyz="0 0 -.5" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="0.083" iyz="0" izz="1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://acrobot/meshes/upper_link.stl" scale="1 1 1"/>
      </geometry>
      <material name="red">
        <color rgba="1 0 0 1"/>
      </material>
    </visual>
    <collision name="upper_link_collision">
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <geometry>
        <cylinder length="1.1" radius="0.05"/>
      </geometry>
    </collision>
  </link>

  <link name="lower_link">
    <inertial>
      <origin xyz="0 0 -1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="0.33" iyz="0" izz="1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -1" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://acrobot/meshes/lower_link.dae"/>
      </geometry>
    </visual>
    <collision name="lower_link_collision">
      <origin xyz="0 0 -1" rpy="0 0 0"/>
      <geometry>
        <cylinder length="2.1" radius=".05"/>
      </geometry>
    </collision>
  </link>

  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
  </joint>

  <joint name="shoulder" type="continuous">
    <parent link="base_link"/>
    <child link="upper_link"/>
    <origin xyz="0 0.15 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.1"/>
  </joint>

  <joint name="elbow" type="continuous">
    <parent link="upper_link"/>
    <child link="lower_link"/>
    <origin xyz="0 0.1 -1"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.1"/>
  </joint>

  <transmission type="SimpleTransmission" name="elbow_trans">
    <actuator name="elbow"/>
    <joint name="elbow"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>

  <gazebo reference="upper_link">
    <material>Gazebo/Red</material>
    <mu1>0.2</mu1>
  </gazebo>

  <frame name="hand" link="lower_link" xyz="0 0 -2.1" rpy="0 0 0"/>
</robot>
