<?xml version="1.0"?>
<!--
  The pitch stability monitor (pitchstab_monitor) with the package's default parameters and a vehicle
  file, for colcon users:

    ros2 launch pitchstab_ros monitor.launch.xml vehicle:=reentry_probe use_sim_time:=true

  Parameter files are loaded in order, later files win: params_file (every node default), then the
  vehicle file. The node subscribes to its inputs relative to its namespace (velocity, altitude,
  density, thrust, ...) and publishes ~/warning, ~/coefficients, ~/forecast, ~/envelope and
  /diagnostics (docs/interface.md). managed:=true starts it as a lifecycle node (the managed option of
  pitchstab_monitor): it waits unconfigured for configure and activate (lifecycle_msgs ~/change_state).
-->
<launch>
  <arg name="vehicle" default="reentry_probe"
       description="shipped vehicle file config/vehicles/VEHICLE.yaml (ignored when vehicle_file is given)">
    <choice value="finned_missile"/>
    <choice value="reentry_probe"/>
    <choice value="slender_reentry"/>
    <choice value="unstable_body"/>
  </arg>
  <arg name="vehicle_file" default="$(find-pkg-share pitchstab_ros)/config/vehicles/$(var vehicle).yaml"
       description="path of the vehicle parameter file (default: the shipped file named by vehicle)"/>
  <arg name="params_file" default="$(find-pkg-share pitchstab_ros)/config/pitchstab.yaml"
       description="node parameters loaded before the vehicle file (default: the package defaults)"/>
  <arg name="use_sim_time" default="false"
       description="follow /clock (true in a sim loop or under ros2 bag play --clock)"/>
  <arg name="namespace" default=""
       description="namespace of the monitor, its inputs and its ~/ outputs (default: the root)"/>
  <arg name="node_name" default="pitchstab_monitor"
       description="node name; the outputs are /NAMESPACE/NODE_NAME/warning, ..."/>
  <arg name="managed" default="false"
       description="true: a lifecycle (managed) node, configured and activated through ~/change_state">
    <choice value="false"/>
    <choice value="true"/>
  </arg>

  <node pkg="pitchstab_ros" exec="pitchstab_monitor" name="$(var node_name)"
        namespace="$(var namespace)" output="screen" unless="$(var managed)">
    <param from="$(var params_file)"/>
    <param from="$(var vehicle_file)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
  <node pkg="pitchstab_ros" exec="pitchstab_monitor" name="$(var node_name)"
        namespace="$(var namespace)" output="screen" args="--managed" if="$(var managed)">
    <param from="$(var params_file)"/>
    <param from="$(var vehicle_file)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
</launch>
