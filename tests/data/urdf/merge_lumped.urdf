<?xml version="1.0"?>
<!-- merge_fixed.urdf with the weight lumped into link1 by hand.  Parts in link1's frame: link1 (2 kg at
     (0, 0, -1/2), I = diag(0.05, 0.04, 0.07)) and the weight (1 kg at (0.1, 0, -1); its
     diag(0.01, 0.02, 0.03) turned by Rz(pi/2) is diag(0.02, 0.01, 0.03)).  Lumped: m = 3 kg,
     c = (0.1/3, 0, -2/3); offsets d = (-1/30, 0, 1/6) for link1 and (1/15, 0, -1/3) for the weight; parallel
     axes m (|d|^2 1 - d d'):
       ixx = 0.05 + 0.02 + 2/36 + 1/9               = 0.07 + 1/6
       iyy = 0.04 + 0.01 + 2 (26/900) + 26/225      = 0.05 + 156/900
       izz = 0.07 + 0.03 + 2/900 + 1/225            = 0.1 + 6/900
       ixz = -(2 (-1/30)(1/6) + (1/15)(-1/3))       = 1/30
     The elbow's origin composes the weight's (xyz 0.1 0 -1, Rz(pi/2)) with its own (0 0 -0.2). -->
<robot name="merge_test">
  <link name="world"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.03333333333333333 0 -0.6666666666666666"/>
      <mass value="3"/>
      <inertia ixx="0.23666666666666666" ixy="0" ixz="0.03333333333333333" iyy="0.22333333333333333" iyz="0"
               izz="0.10666666666666667"/>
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
  <joint name="q2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.1 0 -1.2" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
