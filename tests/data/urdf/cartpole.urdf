<?xml version="1.0"?>
<!-- A cart-pole in the style of Drake's examples/multibody/cart_pole: a 10 kg cart sliding along x on a
     prismatic joint from the world, a 1 kg point mass on a 0.5 m massless pole, hanging down along -z at
     q = 0, the pin about -y.  Light viscous damping on both joints. -->
<robot name="CartPole">
  <link name="world"/>
  <link name="Cart">
    <inertial>
      <mass value="10.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.24 0.12 0.12"/>
      </geometry>
    </visual>
  </link>
  <link name="Pole">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25"/>
      <geometry>
        <cylinder radius="0.025" length="0.5"/>
      </geometry>
    </visual>
  </link>
  <joint name="CartSlider" type="prismatic">
    <parent link="world"/>
    <child link="Cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="10"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="PolePin" type="continuous">
    <parent link="Cart"/>
    <child link="Pole"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="0.01"/>
  </joint>
</robot>
