<?xml version="1.0"?>
<!-- CORHDA for RViz's RobotModel display: the frame (corhda_frame, thesis axes, +y up) and the EE.
     The EE link is placed by TF (tf_publisher: corhda_frame -> ee), not by joints; world -> corhda_frame
     is tf_publisher's static transform. Frame box 1.2 x 1.6 x 1.8 m (config/corhda.yaml frame_max);
     the EE box matches marker_publisher's (0.12 x 0.10 x 0.12 m, centre 0.05 m above O'). -->
<robot name="corhda">
  <material name="frame_grey"><color rgba="0.6 0.6 0.6 0.15"/></material>
  <material name="ee_orange"><color rgba="0.9 0.6 0.1 0.8"/></material>
  <link name="corhda_frame">
    <visual>
      <origin xyz="0.6 0.8 0.9" rpy="0 0 0"/>
      <geometry><box size="1.2 1.6 1.8"/></geometry>
      <material name="frame_grey"/>
    </visual>
  </link>
  <link name="ee">
    <visual>
      <origin xyz="0 0.05 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.10 0.12"/></geometry>
      <material name="ee_orange"/>
    </visual>
  </link>
</robot>
