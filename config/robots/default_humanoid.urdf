<?xml version="1.0"?>
<!-- Our default humanoid (project-authored, no meshes): 24 revolute joints - 6 per leg, waist yaw/pitch,
     neck yaw/pitch, 4 per arm. Frames follow REP-103 (x forward, y left, z up); at q = 0 it stands
     straight with arms hanging, pelvis origin between the hips. Segment lengths are those of a
     ~1.6 m person (thigh/shin 0.40 m, upper arm 0.27 m, forearm 0.25 m). Pitch joints turn about +y,
     so knee flexion is positive and elbow flexion negative (as on the Unitree G1). -->
<robot name="default_humanoid">
  <link name="world"/>
  <joint name="floating_base_joint" type="floating">
    <parent link="world"/>
    <child link="pelvis"/>
  </joint>
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0800" ixy="0" ixz="0" iyy="0.0800" iyz="0" izz="0.0800"/>
    </inertial>
  </link>
  <link name="left_hip_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="left_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="left_thigh_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0400" ixy="0" ixz="0" iyy="0.0400" iyz="0" izz="0.0400"/>
    </inertial>
  </link>
  <link name="left_shin_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0300" ixy="0" ixz="0" iyy="0.0300" iyz="0" izz="0.0300"/>
    </inertial>
  </link>
  <link name="left_ankle_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0030" ixy="0" ixz="0" iyy="0.0030" iyz="0" izz="0.0030"/>
    </inertial>
  </link>
  <link name="left_foot_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="left_toe_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0010" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0010"/>
    </inertial>
  </link>
  <link name="right_hip_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="right_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="right_thigh_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0400" ixy="0" ixz="0" iyy="0.0400" iyz="0" izz="0.0400"/>
    </inertial>
  </link>
  <link name="right_shin_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0300" ixy="0" ixz="0" iyy="0.0300" iyz="0" izz="0.0300"/>
    </inertial>
  </link>
  <link name="right_ankle_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0030" ixy="0" ixz="0" iyy="0.0030" iyz="0" izz="0.0030"/>
    </inertial>
  </link>
  <link name="right_foot_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="right_toe_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0010" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0010"/>
    </inertial>
  </link>
  <link name="waist_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="torso_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.1200" ixy="0" ixz="0" iyy="0.1200" iyz="0" izz="0.1200"/>
    </inertial>
  </link>
  <link name="neck_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0030" ixy="0" ixz="0" iyy="0.0030" iyz="0" izz="0.0030"/>
    </inertial>
  </link>
  <link name="head_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0300" ixy="0" ixz="0" iyy="0.0300" iyz="0" izz="0.0300"/>
    </inertial>
  </link>
  <link name="left_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0050" ixy="0" ixz="0" iyy="0.0050" iyz="0" izz="0.0050"/>
    </inertial>
  </link>
  <link name="left_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0050" ixy="0" ixz="0" iyy="0.0050" iyz="0" izz="0.0050"/>
    </inertial>
  </link>
  <link name="left_upper_arm_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0150" ixy="0" ixz="0" iyy="0.0150" iyz="0" izz="0.0150"/>
    </inertial>
  </link>
  <link name="left_forearm_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="left_hand_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0040" ixy="0" ixz="0" iyy="0.0040" iyz="0" izz="0.0040"/>
    </inertial>
  </link>
  <link name="right_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0050" ixy="0" ixz="0" iyy="0.0050" iyz="0" izz="0.0050"/>
    </inertial>
  </link>
  <link name="right_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0050" ixy="0" ixz="0" iyy="0.0050" iyz="0" izz="0.0050"/>
    </inertial>
  </link>
  <link name="right_upper_arm_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0150" ixy="0" ixz="0" iyy="0.0150" iyz="0" izz="0.0150"/>
    </inertial>
  </link>
  <link name="right_forearm_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0100" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0100"/>
    </inertial>
  </link>
  <link name="right_hand_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0040" ixy="0" ixz="0" iyy="0.0040" iyz="0" izz="0.0040"/>
    </inertial>
  </link>
  <joint name="left_hip_pitch_joint" type="revolute">
    <origin xyz="0 0.09 -0.06" rpy="0 0 0"/>
    <parent link="pelvis"/>
    <child link="left_hip_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="20"/>
  </joint>
  <joint name="left_hip_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_hip_pitch_link"/>
    <child link="left_hip_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="2.0" effort="150" velocity="20"/>
  </joint>
  <joint name="left_hip_yaw_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_hip_roll_link"/>
    <child link="left_thigh_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="100" velocity="20"/>
  </joint>
  <joint name="left_knee_joint" type="revolute">
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <parent link="left_thigh_link"/>
    <child link="left_shin_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.6" effort="150" velocity="20"/>
  </joint>
  <joint name="left_ankle_pitch_joint" type="revolute">
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <parent link="left_shin_link"/>
    <child link="left_ankle_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.6" effort="60" velocity="20"/>
  </joint>
  <joint name="left_ankle_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_ankle_pitch_link"/>
    <child link="left_foot_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="40" velocity="20"/>
  </joint>
  <joint name="left_toe_joint" type="fixed">
    <origin xyz="0.14 0 -0.06" rpy="0 0 0"/>
    <parent link="left_foot_link"/>
    <child link="left_toe_link"/>
  </joint>
  <joint name="right_hip_pitch_joint" type="revolute">
    <origin xyz="0 -0.09 -0.06" rpy="0 0 0"/>
    <parent link="pelvis"/>
    <child link="right_hip_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="20"/>
  </joint>
  <joint name="right_hip_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_hip_pitch_link"/>
    <child link="right_hip_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="0.5" effort="150" velocity="20"/>
  </joint>
  <joint name="right_hip_yaw_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_hip_roll_link"/>
    <child link="right_thigh_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="100" velocity="20"/>
  </joint>
  <joint name="right_knee_joint" type="revolute">
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <parent link="right_thigh_link"/>
    <child link="right_shin_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.6" effort="150" velocity="20"/>
  </joint>
  <joint name="right_ankle_pitch_joint" type="revolute">
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <parent link="right_shin_link"/>
    <child link="right_ankle_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.6" effort="60" velocity="20"/>
  </joint>
  <joint name="right_ankle_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_ankle_pitch_link"/>
    <child link="right_foot_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="40" velocity="20"/>
  </joint>
  <joint name="right_toe_joint" type="fixed">
    <origin xyz="0.14 0 -0.06" rpy="0 0 0"/>
    <parent link="right_foot_link"/>
    <child link="right_toe_link"/>
  </joint>
  <joint name="waist_yaw_joint" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="pelvis"/>
    <child link="waist_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="80" velocity="10"/>
  </joint>
  <joint name="waist_pitch_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="waist_yaw_link"/>
    <child link="torso_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.9" effort="80" velocity="10"/>
  </joint>
  <joint name="neck_yaw_joint" type="revolute">
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <parent link="torso_link"/>
    <child link="neck_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="20" velocity="10"/>
  </joint>
  <joint name="neck_pitch_joint" type="revolute">
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <parent link="neck_yaw_link"/>
    <child link="head_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.8" effort="20" velocity="10"/>
  </joint>
  <joint name="left_shoulder_pitch_joint" type="revolute">
    <origin xyz="0 0.18 0.32" rpy="0 0 0"/>
    <parent link="torso_link"/>
    <child link="left_shoulder_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="2.6" effort="40" velocity="15"/>
  </joint>
  <joint name="left_shoulder_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_shoulder_pitch_link"/>
    <child link="left_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="3.0" effort="40" velocity="15"/>
  </joint>
  <joint name="left_shoulder_yaw_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_shoulder_roll_link"/>
    <child link="left_upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="15"/>
  </joint>
  <joint name="left_elbow_joint" type="revolute">
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
    <parent link="left_upper_arm_link"/>
    <child link="left_forearm_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="20" velocity="15"/>
  </joint>
  <joint name="left_wrist_joint" type="fixed">
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <parent link="left_forearm_link"/>
    <child link="left_hand_link"/>
  </joint>
  <joint name="right_shoulder_pitch_joint" type="revolute">
    <origin xyz="0 -0.18 0.32" rpy="0 0 0"/>
    <parent link="torso_link"/>
    <child link="right_shoulder_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="2.6" effort="40" velocity="15"/>
  </joint>
  <joint name="right_shoulder_roll_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="0.3" effort="40" velocity="15"/>
  </joint>
  <joint name="right_shoulder_yaw_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_shoulder_roll_link"/>
    <child link="right_upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="15"/>
  </joint>
  <joint name="right_elbow_joint" type="revolute">
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
    <parent link="right_upper_arm_link"/>
    <child link="right_forearm_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="20" velocity="15"/>
  </joint>
  <joint name="right_wrist_joint" type="fixed">
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <parent link="right_forearm_link"/>
    <child link="right_hand_link"/>
  </joint>
</robot>
