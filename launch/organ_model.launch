<?xml version="1.0"?>
<!-- The particle organ model node with a patient config. Every topic and service of the node is
     private (~name, e.g. /organ_model/particles) and may be remapped. See docs/node.md.
     roslaunch particle_organ_model organ_model.launch patient_config:=/abs/path/patient.yaml rviz:=true -->
<launch>
  <arg name="patient_config" doc="patient config YAML (scene format, docs/anim.md)"/>
  <arg name="rviz" default="false" doc="also start rviz on config/rviz/organ_model.rviz"/>
  <arg name="rviz_config" default="$(find particle_organ_model)/config/rviz/organ_model.rviz"
       doc="the rviz configuration opened with rviz:=true"/>
  <arg name="node_name" default="organ_model" doc="node name (= namespace of its topics)"/>
  <arg name="world_frame" default="world" doc="parent of the patient frame"/>
  <arg name="patient_frame" default="patient" doc="frame of every published datum"/>
  <arg name="patient_pose" default="[0, 0, 0, 0, 0, 0]"
       doc="patient frame in the world frame: [x, y, z (m), roll, pitch, yaw (rad)]"/>
  <arg name="publish_rate" default="30.0" doc="[Hz] rate of particles, markers, surfaces, state"/>
  <arg name="dt" default="0.0" doc="[s] integrator step override; 0 = the patient config's"/>
  <arg name="real_time" default="true" doc="pace to real time (false: as fast as possible)"/>
  <arg name="time_scale" default="1.0" doc="simulated seconds per wall second when real_time"/>
  <arg name="start_paused" default="false"/>
  <arg name="reconstruct_on_start" default="true"/>
  <arg name="allowed_mesh_dirs" default="[]" doc="directories ~reconstruct may read mesh files from"/>
  <arg name="allowed_model_dirs" default="[]" doc="directories ~save_model / ~load_model may use"/>
  <arg name="output" default="screen"/>

  <node pkg="particle_organ_model" type="organ_model_node" name="$(arg node_name)"
        output="$(arg output)" required="true">
    <param name="patient_config" value="$(arg patient_config)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="patient_frame" value="$(arg patient_frame)"/>
    <rosparam param="patient_pose" subst_value="true">$(arg patient_pose)</rosparam>
    <param name="publish_rate" value="$(arg publish_rate)"/>
    <param name="dt" value="$(arg dt)"/>
    <param name="real_time" value="$(arg real_time)"/>
    <param name="time_scale" value="$(arg time_scale)"/>
    <param name="start_paused" value="$(arg start_paused)"/>
    <param name="reconstruct_on_start" value="$(arg reconstruct_on_start)"/>
    <rosparam param="allowed_mesh_dirs" subst_value="true">$(arg allowed_mesh_dirs)</rosparam>
    <rosparam param="allowed_model_dirs" subst_value="true">$(arg allowed_model_dirs)</rosparam>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="$(anon rviz)"
        args="-d $(arg rviz_config)"/>
</launch>
