<?xml version="1.0" encoding="utf-8"?>
<!--
  The MIT Humanoid with its arms fixed: the robot of pbrsc's built-in
  `humanoid` environment.

  Written for pbrsc from the robot's published figures (link masses and
  inertias, joint frames and axes, limits, collision primitives, rotor
  inertias). Collision geometry only: pbrsc draws robots from link frames and
  these primitives, so there are no meshes and no visual elements.

  Layout: the torso, then the left leg and the right leg from hip to foot
  (the order of the ten actuated joints), then the two arms, which hang from
  the torso on fixed joints. Units: m, kg, kg m^2, rad, N m.

  Extension: `rotor_inertia` on <dynamics> is the reflected inertia of the
  joint's actuator (kg m^2). pbrsc adds it to the joint's diagonal of the mass
  matrix (the simulator's "armature").

  Note on the feet: their Iyy is 0.08, not the 0.000806 of the foot alone.
  The figure was raised to stand in for the ankle actuator's inertia; it makes
  the tensor violate the triangle inequality (Ixx + Izz < Iyy). It is kept
  because the study trained with it; see ARCHITECTURE.md, "Environment".
-->
<robot name="mit_humanoid">

  <!-- ============================ torso ============================ -->
  <link name="base">
    <inertial>
      <origin xyz="0.009598 0.000935 0.151714" rpy="0 0 0"/>
      <mass value="7.954054"/>
      <inertia ixx="0.168459" ixy="0.000124" ixz="0.006493"
               iyy="0.101358" iyz="0.000278" izz="0.091754"/>
    </inertial>
    <collision>
      <origin xyz="0.023 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.15 0.3 0.35"/></geometry>
    </collision>
  </link>

  <!-- ============================ left leg ============================ -->
  <joint name="left_hip_yaw" type="revolute">
    <parent link="base"/>
    <child link="left_hip_yaw"/>
    <origin xyz="0 0.082 0" rpy="0 -0.174533 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-6.28" upper="6.28" effort="34" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.01188"/>
  </joint>
  <link name="left_hip_yaw">
    <inertial>
      <origin xyz="-0.065362 -0.000128 -0.063947" rpy="0 0 0"/>
      <mass value="0.842752"/>
      <inertia ixx="0.001502" ixy="0.000004" ixz="0.000533"
               iyy="0.001361" iyz="0" izz="0.001170"/>
    </inertial>
  </link>

  <joint name="left_hip_abad" type="revolute">
    <parent link="left_hip_yaw"/>
    <child link="left_hip_abad"/>
    <origin xyz="-0.06435 0 -0.07499" rpy="0 0.436332 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.28" upper="6.28" effort="34" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.01188"/>
  </joint>
  <link name="left_hip_abad">
    <inertial>
      <origin xyz="0.067579 -0.013035 0.000132" rpy="0 0 0"/>
      <mass value="1.199631"/>
      <inertia ixx="0.001745" ixy="0.000003" ixz="-0.000082"
               iyy="0.003338" iyz="-0.000010" izz="0.001951"/>
    </inertial>
  </link>

  <joint name="left_hip_pitch" type="revolute">
    <parent link="left_hip_abad"/>
    <child link="left_upper_leg"/>
    <origin xyz="0.08837 -0.00284 -0.01385" rpy="0 -0.261799 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.28" upper="6.28" effort="72" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.0198"/>
  </joint>
  <link name="left_upper_leg">
    <inertial>
      <origin xyz="-0.001100 0.026032 -0.078842" rpy="0 0 0"/>
      <mass value="2.634789"/>
      <inertia ixx="0.024489" ixy="0.000068" ixz="0.000512"
               iyy="0.026049" iyz="0.002657" izz="0.003812"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.18"/></geometry>
    </collision>
  </link>

  <joint name="left_knee" type="revolute">
    <parent link="left_upper_leg"/>
    <child link="left_lower_leg"/>
    <origin xyz="-0.01306 0 -0.24916" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="3" effort="144" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.0792"/>
  </joint>
  <link name="left_lower_leg">
    <inertial>
      <origin xyz="0.005232 0.000457 -0.131581" rpy="0 0 0"/>
      <mass value="0.346291"/>
      <inertia ixx="0.002952" ixy="0" ixz="0.000083"
               iyy="0.002943" iyz="0.000033" izz="0.000238"/>
    </inertial>
    <!-- shorter than the right shank's in the published figures; kept as published -->
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.16"/></geometry>
    </collision>
  </link>

  <joint name="left_ankle" type="revolute">
    <parent link="left_lower_leg"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.2785" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="68" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.04752"/>
  </joint>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.022696 0 -0.013879" rpy="0 0 0"/>
      <mass value="0.279583"/>
      <inertia ixx="0.000092" ixy="0" ixz="-0.000054"
               iyy="0.08" iyz="0" izz="0.000769"/>
    </inertial>
    <!-- the sole: 0.17 long, 0.05 wide, 0.02 thick once turned by the roll -->
    <collision>
      <origin xyz="0.02 0 -0.03" rpy="1.57079 0 0"/>
      <geometry><box size="0.17 0.02 0.05"/></geometry>
    </collision>
  </link>

  <!-- ============================ right leg ============================ -->
  <!-- The mirror image of the left leg. Its yaw and ab/ad axes are mirrored
       too, so equal angles on both sides give a mirror-symmetric pose (both
       hips abduct for a positive ab/ad angle). -->
  <joint name="right_hip_yaw" type="revolute">
    <parent link="base"/>
    <child link="right_hip_yaw"/>
    <origin xyz="0 -0.082 0" rpy="0 -0.174533 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" effort="34" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.01188"/>
  </joint>
  <link name="right_hip_yaw">
    <inertial>
      <origin xyz="-0.065362 0.000128 -0.063947" rpy="0 0 0"/>
      <mass value="0.842752"/>
      <inertia ixx="0.001502" ixy="-0.000004" ixz="-0.000533"
               iyy="0.001361" iyz="0" izz="0.001170"/>
    </inertial>
  </link>

  <joint name="right_hip_abad" type="revolute">
    <parent link="right_hip_yaw"/>
    <child link="right_hip_abad"/>
    <origin xyz="-0.06435 0 -0.07499" rpy="0 0.436332 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.28" upper="6.28" effort="34" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.01188"/>
  </joint>
  <link name="right_hip_abad">
    <inertial>
      <origin xyz="0.067579 0.013035 0.000132" rpy="0 0 0"/>
      <mass value="1.199631"/>
      <inertia ixx="0.001745" ixy="-0.000003" ixz="0.000082"
               iyy="0.003338" iyz="-0.000010" izz="0.001951"/>
    </inertial>
  </link>

  <joint name="right_hip_pitch" type="revolute">
    <parent link="right_hip_abad"/>
    <child link="right_upper_leg"/>
    <origin xyz="0.08837 0.00284 -0.01385" rpy="0 -0.261799 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.28" upper="6.28" effort="72" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.0198"/>
  </joint>
  <link name="right_upper_leg">
    <inertial>
      <origin xyz="-0.001100 -0.026032 -0.078842" rpy="0 0 0"/>
      <mass value="2.634789"/>
      <inertia ixx="0.024489" ixy="-0.000068" ixz="-0.000512"
               iyy="0.026049" iyz="0.002657" izz="0.003812"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.18"/></geometry>
    </collision>
  </link>

  <joint name="right_knee" type="revolute">
    <parent link="right_upper_leg"/>
    <child link="right_lower_leg"/>
    <origin xyz="-0.01306 0 -0.24916" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="3" effort="144" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.0792"/>
  </joint>
  <link name="right_lower_leg">
    <inertial>
      <origin xyz="0.005232 -0.000457 -0.131581" rpy="0 0 0"/>
      <mass value="0.346291"/>
      <inertia ixx="0.002952" ixy="0" ixz="-0.000083"
               iyy="0.002943" iyz="0.000033" izz="0.000238"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.18"/></geometry>
    </collision>
  </link>

  <joint name="right_ankle" type="revolute">
    <parent link="right_lower_leg"/>
    <child link="right_foot"/>
    <origin xyz="0 0 -0.2785" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="68" velocity="50"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.04752"/>
  </joint>
  <link name="right_foot">
    <inertial>
      <origin xyz="0.022696 0 -0.013879" rpy="0 0 0"/>
      <mass value="0.279583"/>
      <inertia ixx="0.000092" ixy="0" ixz="0.000054"
               iyy="0.08" iyz="0" izz="0.000769"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0 -0.03" rpy="1.57079 0 0"/>
      <geometry><box size="0.17 0.02 0.05"/></geometry>
    </collision>
  </link>

  <!-- ============================ left arm (fixed) ============================ -->
  <!-- Shoulder pitch, shoulder ab/ad, shoulder yaw and elbow are welded in the
       pose below; the hand is a small disc at the end of the forearm. -->
  <joint name="left_shoulder_pitch" type="fixed">
    <parent link="base"/>
    <child link="left_shoulder"/>
    <origin xyz="0.01911 0.17608 0.30392" rpy="0 0.524 0"/>
  </joint>
  <link name="left_shoulder">
    <inertial>
      <origin xyz="0.009518 0.053027 0.000060" rpy="0 0 0"/>
      <mass value="0.788506"/>
      <inertia ixx="0.001363" ixy="0.000024" ixz="-0.000002"
               iyy="0.000759" iyz="0.000001" izz="0.000866"/>
    </inertial>
  </link>

  <joint name="left_shoulder_abad" type="fixed">
    <parent link="left_shoulder"/>
    <child link="left_shoulder_2"/>
    <origin xyz="0 0.05760 0" rpy="0 0 0"/>
  </joint>
  <link name="left_shoulder_2">
    <inertial>
      <origin xyz="0.000117 0.000122 -0.082758" rpy="0 0 0"/>
      <mass value="0.801249"/>
      <inertia ixx="0.001136" ixy="0.000001" ixz="0.000016"
               iyy="0.001175" iyz="0.000001" izz="0.001241"/>
    </inertial>
  </link>

  <joint name="left_shoulder_yaw" type="fixed">
    <parent link="left_shoulder_2"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0 -0.10250" rpy="0 0 0"/>
  </joint>
  <link name="left_upper_arm">
    <inertial>
      <origin xyz="-0.000073 -0.016471 -0.063210" rpy="0 0 0"/>
      <mass value="0.905588"/>
      <inertia ixx="0.001353" ixy="0.000002" ixz="0.000001"
               iyy="0.001804" iyz="-0.000061" izz="0.000796"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01 -0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.15"/></geometry>
    </collision>
  </link>

  <joint name="left_elbow" type="fixed">
    <parent link="left_upper_arm"/>
    <child link="left_lower_arm"/>
    <origin xyz="0 0 -0.15750" rpy="0 -1.57 0"/>
  </joint>
  <link name="left_lower_arm">
    <inertial>
      <origin xyz="-0.007103 -0.000073 -0.099203" rpy="0 0 0"/>
      <mass value="0.348390"/>
      <inertia ixx="0.003400" ixy="0" ixz="-0.000049"
               iyy="0.003453" iyz="-0.000002" izz="0.000078"/>
    </inertial>
    <collision>
      <origin xyz="-0.01 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.15"/></geometry>
    </collision>
  </link>

  <joint name="left_hand_link" type="fixed">
    <parent link="left_lower_arm"/>
    <child link="left_hand"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
  </joint>
  <link name="left_hand">
    <!-- a point-like 10 g hand: no rotational inertia of its own -->
    <inertial>
      <origin xyz="0 0 -0.27" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.57079 0 0"/>
      <geometry><cylinder radius="0.025" length="0.015"/></geometry>
    </collision>
  </link>

  <!-- ============================ right arm (fixed) ============================ -->
  <joint name="right_shoulder_pitch" type="fixed">
    <parent link="base"/>
    <child link="right_shoulder"/>
    <origin xyz="0.01911 -0.17608 0.30392" rpy="0 0.524 0"/>
  </joint>
  <link name="right_shoulder">
    <inertial>
      <origin xyz="0.009518 -0.053027 0.000060" rpy="0 0 0"/>
      <mass value="0.788506"/>
      <inertia ixx="0.001363" ixy="-0.000024" ixz="0.000002"
               iyy="0.000759" iyz="0.000001" izz="0.000866"/>
    </inertial>
  </link>

  <joint name="right_shoulder_abad" type="fixed">
    <parent link="right_shoulder"/>
    <child link="right_shoulder_2"/>
    <origin xyz="0 -0.05760 0" rpy="0 0 0"/>
  </joint>
  <link name="right_shoulder_2">
    <inertial>
      <origin xyz="0.000117 -0.000122 -0.082758" rpy="0 0 0"/>
      <mass value="0.801249"/>
      <inertia ixx="0.001136" ixy="-0.000001" ixz="-0.000016"
               iyy="0.001175" iyz="0.000001" izz="0.001241"/>
    </inertial>
  </link>

  <joint name="right_shoulder_yaw" type="fixed">
    <parent link="right_shoulder_2"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 -0.10250" rpy="0 0 0"/>
  </joint>
  <link name="right_upper_arm">
    <inertial>
      <origin xyz="-0.000073 0.016471 -0.063210" rpy="0 0 0"/>
      <mass value="0.905588"/>
      <inertia ixx="0.001353" ixy="-0.000002" ixz="-0.000001"
               iyy="0.001804" iyz="-0.000061" izz="0.000796"/>
    </inertial>
    <!-- placed as published: the same offset as the left upper arm's -->
    <collision>
      <origin xyz="0 -0.01 -0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.15"/></geometry>
    </collision>
  </link>

  <joint name="right_elbow" type="fixed">
    <parent link="right_upper_arm"/>
    <child link="right_lower_arm"/>
    <origin xyz="0 0 -0.15750" rpy="0 -1.57 0"/>
  </joint>
  <link name="right_lower_arm">
    <inertial>
      <origin xyz="-0.007103 -0.000073 -0.099203" rpy="0 0 0"/>
      <mass value="0.348390"/>
      <inertia ixx="0.003400" ixy="0" ixz="-0.000049"
               iyy="0.003453" iyz="-0.000002" izz="0.000078"/>
    </inertial>
    <collision>
      <origin xyz="-0.01 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.15"/></geometry>
    </collision>
  </link>

  <joint name="right_hand_link" type="fixed">
    <parent link="right_lower_arm"/>
    <child link="right_hand"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
  </joint>
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 -0.27" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.57079 0 0"/>
      <geometry><cylinder radius="0.025" length="0.015"/></geometry>
    </collision>
  </link>
</robot>
