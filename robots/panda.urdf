<?xml version="1.0"?>
<!-- Franka Emika Panda (FER) arm with the Franka Hand flange, written from the published modified-DH table
     (frankaemika/docs control_parameters.rst) as URDF joint origins, the FCI joint limits
     (control-parameters-joint-panda.csv) and the hand offsets (franka_ros panda_hand_joint rpy 0 0 -pi/4,
     tcp 0.1034 m). Masses and centres of mass are the identified values published in franka-rs 0.4.0
     tests/data/fer.urdf (Apache-2.0); the identified inertia tensors there are not physically consistent
     (negative diagonals), so the tensors below are those of solid cylinders of each link's size about its
     centre of mass. The base (link0) and hand masses are estimates. No meshes: sous needs kinematics and limits only. -->
<robot name="panda">
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.025566 -2.8e-05 0.057332" rpy="0 0 0"/>
      <mass value="2.814271"/>
      <inertia ixx="0.010296" ixy="0" ixz="0" iyy="0.010296" iyz="0" izz="0.011398"/>
    </inertial>
  </link>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0.008212 -0.012489 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.036949" ixy="0" ixz="0" iyy="0.036949" iyz="0" izz="0.008947"/>
    </inertial>
  </link>
  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.008847 -0.027479 -0.108458" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.003687" ixy="0" ixz="0" iyy="0.003687" iyz="0" izz="0.001164"/>
    </inertial>
  </link>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.028418 0.038588 -0.066799" rpy="0 0 0"/>
      <mass value="3.226079"/>
      <inertia ixx="0.021077" ixy="0" ixz="0" iyy="0.021077" iyz="0" izz="0.005807"/>
    </inertial>
  </link>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.052924 0.104166 0.028073" rpy="0 0 0"/>
      <mass value="3.588634"/>
      <inertia ixx="0.023446" ixy="0" ixz="0" iyy="0.023446" iyz="0" izz="0.006460"/>
    </inertial>
  </link>
  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.008199 0.04485 -0.039125" rpy="0 0 0"/>
      <mass value="1.224661"/>
      <inertia ixx="0.010287" ixy="0" ixz="0" iyy="0.010287" iyz="0" izz="0.002204"/>
    </inertial>
  </link>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.060643 -0.013792 -0.013277" rpy="0 0 0"/>
      <mass value="1.66527"/>
      <inertia ixx="0.003761" ixy="0" ixz="0" iyy="0.003761" iyz="0" izz="0.002082"/>
    </inertial>
  </link>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.008499 -0.000635 0.060902" rpy="0 0 0"/>
      <mass value="0.734747"/>
      <inertia ixx="0.000906" ixy="0" ixz="0" iyy="0.000906" iyz="0" izz="0.000588"/>
    </inertial>
  </link>
  <link name="panda_link8"/>
  <link name="panda_hand">
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.000900" ixy="0" ixz="0" iyy="0.000900" iyz="0" izz="0.000584"/>
    </inertial>
  </link>
  <link name="panda_hand_tcp"/>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_hand_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
</robot>
