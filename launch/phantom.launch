<?xml version="1.0"?>
<!-- The embedded default: the breathing thorax phantom (config/patients/phantom.yaml).
     roslaunch particle_organ_model phantom.launch rviz:=true -->
<launch>
  <arg name="rviz" default="false"/>
  <arg name="publish_rate" default="30.0"/>
  <arg name="real_time" default="true"/>
  <arg name="time_scale" default="1.0"/>
  <arg name="world_frame" default="world"/>
  <arg name="patient_frame" default="patient"/>
  <arg name="output" default="screen"/>
  <include file="$(find particle_organ_model)/launch/organ_model.launch">
    <arg name="patient_config" value="$(find particle_organ_model)/config/patients/phantom.yaml"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="rviz_config" value="$(find particle_organ_model)/config/rviz/phantom.rviz"/>
    <arg name="publish_rate" value="$(arg publish_rate)"/>
    <arg name="real_time" value="$(arg real_time)"/>
    <arg name="time_scale" value="$(arg time_scale)"/>
    <arg name="world_frame" value="$(arg world_frame)"/>
    <arg name="patient_frame" value="$(arg patient_frame)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
  <!-- rviz shows the organs' surfaces (the particles are on ~particles, the cloud display of
       config/rviz/phantom.rviz), so that the view reads as a thorax. -->
  <param name="organ_model/marker_particles" value="false"/>
</launch>
