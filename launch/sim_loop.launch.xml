<?xml version="1.0"?>
<!--
  A closed sim loop: the flight simulator (pitchstab_sim) publishes /clock and the monitor's inputs
  for a scenario, and the monitor follows them on sim time:

    ros2 launch pitchstab_ros sim_loop.launch.xml scenario:=coasting_ascent vehicle:=finned_missile

  The monitor must assume the scenario's vehicle (the "vehicle:" key of
  config/scenarios/SCENARIO.yaml): coasting_ascent flies finned_missile; constant_acceleration,
  constant_speed and slender_reentry fly slender_reentry; reentry_probe and unstable_body fly the
  vehicle of their name. The simulator holds the flight until the monitor subscribes to velocity
  and /clock (as pitchstab_demo does), then plays it out and exits; the monitor keeps running.
-->
<launch>
  <arg name="scenario" default="reentry_probe"
       description="shipped scenario config/scenarios/SCENARIO.yaml">
    <choice value="coasting_ascent"/>
    <choice value="constant_acceleration"/>
    <choice value="constant_speed"/>
    <choice value="reentry_probe"/>
    <choice value="slender_reentry"/>
    <choice value="unstable_body"/>
  </arg>
  <arg name="vehicle" default="reentry_probe"
       description="vehicle file of the monitor, config/vehicles/VEHICLE.yaml: the scenario's vehicle">
    <choice value="finned_missile"/>
    <choice value="reentry_probe"/>
    <choice value="slender_reentry"/>
    <choice value="unstable_body"/>
  </arg>
  <arg name="rate_factor" default="1.0"
       description="seconds of flight played per wall second (pitchstab_sim --rate-factor)"/>
  <arg name="wait_for_subscribers" default="1"
       description="the simulator starts when velocity and /clock each have this many subscribers"/>
  <arg name="namespace" default=""
       description="namespace of the simulator and the monitor (their topics meet in it; /clock stays global)"/>

  <node pkg="pitchstab_ros" exec="pitchstab_sim" name="pitchstab_sim" namespace="$(var namespace)"
        output="screen"
        args="--scenario $(var scenario) --rate-factor $(var rate_factor) --wait-for-subscribers $(var wait_for_subscribers)"/>

  <include file="$(find-pkg-share pitchstab_ros)/launch/monitor.launch.xml">
    <arg name="vehicle" value="$(var vehicle)"/>
    <arg name="use_sim_time" value="true"/>
    <arg name="namespace" value="$(var namespace)"/>
  </include>
</launch>
