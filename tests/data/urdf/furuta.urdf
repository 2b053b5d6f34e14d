<?xml version="1.0"?>
<!-- A Furuta (rotary) pendulum with the numbers of Cazzolato and Prime (2011): an arm (0.300 kg, centre of
     mass at 0.150 m, J1 = 2.48e-2 kg m^2) turning about the vertical z axis, a pendulum (0.075 kg, centre
     of mass 0.148 m below the pivot, J2 = 3.86e-3 kg m^2) at the arm's tip (L1 = 0.278 m) turning about
     the arm's own axis x; the pendulum hangs down along -z at q = 0.  Viscous damping b1 = 1e-4,
     b2 = 2.8e-4 N m s. -->
<robot name="furuta">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0.150 0 0"/>
      <mass value="0.300"/>
      <inertia ixx="1.0e-5" ixy="0" ixz="0" iyy="2.48e-2" iyz="0" izz="2.48e-2"/>
    </inertial>
  </link>
  <link name="pendulum">
    <inertial>
      <origin xyz="0 0 -0.148"/>
      <mass value="0.075"/>
      <inertia ixx="3.86e-3" ixy="0" ixz="0" iyy="3.86e-3" iyz="0" izz="1.0e-6"/>
    </inertial>
  </link>
  <joint name="phi" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="1" velocity="20"/>
    <dynamics damping="1.0e-4"/>
  </joint>
  <joint name="alpha" type="continuous">
    <parent link="arm"/>
    <child link="pendulum"/>
    <origin xyz="0.278 0 0"/>
    <axis xyz="1 0 0"/>
    <dynamics damping="2.8e-4" friction="0"/>
  </joint>
</robot>
