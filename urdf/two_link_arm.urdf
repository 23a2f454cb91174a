<?xml version="1.0"?>
<!-- The paper's two-link arm (Table I; docs/paper_scenario.md), as a URDF.
     It moves in the base's x-z plane: both joints turn about -y, so that q1
     is measured from the horizontal x axis, positive upwards, and gravity is
     the loader's default -z. Each link is 0.4 m long, 2.75 kg, centre of mass
     0.2 m from its joint, 0.15 kg m^2 about its centre of mass for this
     motion (iyy; ixx and izz only make the tensor a rigid body's), viscous
     friction 1 N m s/rad. No position or torque limits: both joints are
     continuous. nmpc::SerialChain<2> read from it equals nmpc::TwoLinkArm
     (tests/urdf/urdf_chain_test.cc). -->
<robot name="two_link_arm">
  <link name="base"/>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="1.0" friction="0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.75"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.15" iyz="0" izz="0.15"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <dynamics damping="1.0" friction="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.75"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.15" iyz="0" izz="0.15"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
