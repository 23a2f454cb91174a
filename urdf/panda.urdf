<?xml version="1.0"?>
<!-- The Franka Emika Panda arm, 7 revolute joints and the flange (link8),
     written for this toolkit from the published kinematic and inertial
     figures of the Panda description distributed with Drake
     (manipulation/models/franka_description, BSD-3-Clause, derived from
     Franka's franka_description): joint origins, axes, limits, link masses,
     centres of mass and inertias (about the centre of mass, link frame). SI
     units; gravity along -z of panda_link0 (the loader's default).
     The source gives no joint friction. This file chooses a viscous damping
     of 0.1 N m s/rad on every joint and no Coulomb friction. Franka's
     reflected rotor inertias (armature) are not a URDF element: give them as
     UrdfChainOptions::armature (0.6057 0.6057 0.4625 0.4625 0.2055 0.2055
     0.2055 kg m^2, as tests/urdf/urdf_chain_test.cc and
     tests/bench/joints_bench.cc do). No hand: the chain ends at
     the flange, panda_link8. -->
<robot name="panda">
  <link name="panda_link0"/>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0 -0.0324958 -0.0675818" rpy="0 0 0"/>
      <mass value="2.74"/>
      <inertia ixx="0.0180416958283" ixy="0" ixz="0" iyy="0.0159136071891" iyz="0.0046758424612" izz="0.00620690827127"/>
    </inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link2">
    <inertial>
      <origin xyz="0 -0.06861 0.0322285" rpy="0 0 0"/>
      <mass value="2.74"/>
      <inertia ixx="0.0182856182281" ixy="0" ixz="0" iyy="0.00621358421175" iyz="-0.00472844221905" izz="0.0161514346309"/>
    </inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.0469893 0.0316374 -0.031704" rpy="0 0 0"/>
      <mass value="2.38"/>
      <inertia ixx="0.00771376630908" ixy="-0.00248490625138" ixz="-0.00332147581033" iyy="0.00989108008727" iyz="-0.00217796151484" izz="0.00811723558464"/>
    </inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.0360446 0.0336853 0.031882" rpy="0 0 0"/>
      <mass value="2.38"/>
      <inertia ixx="0.00799663881132" ixy="0.00347095570217" ixz="-0.00241222942995" iyy="0.00825390705278" iyz="0.00235774044121" izz="0.0102515004345"/>
    </inertial>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link5">
    <inertial>
      <origin xyz="0 0.0610427 -0.104176" rpy="0 0 0"/>
      <mass value="2.74"/>
      <inertia ixx="0.030371374513" ixy="6.50283587108e-07" ixz="-1.05129179916e-05" iyy="0.0288752887402" iyz="-0.00775653445787" izz="0.00444134056164"/>
    </inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.0510509 0.009108 0.0106343" rpy="0 0 0"/>
      <mass value="1.55"/>
      <inertia ixx="0.00303336450376" ixy="-0.000437276865508" ixz="0.000629257294877" iyy="0.00404479911567" iyz="0.000130472021025" izz="0.00558234286039"/>
    </inertial>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.0109695 0.0107965 0.0650411" rpy="0 0 0"/>
      <mass value="0.54"/>
      <inertia ixx="0.000888868887021" ixy="-0.00012239074652" ixz="3.98699829666e-05" iyy="0.000888001373233" iyz="-9.33825115206e-05" izz="0.0007176834609"/>
    </inertial>
  </link>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="panda_link8"/>
</robot>
