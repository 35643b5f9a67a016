<?xml version="1.0"?>
<!--
  The pen-wiggling hand's <ros2_control> tags (issue 12), standalone: the repository has no URDF of the hand
  yet.  Paste this element into the robot description (inside <robot>) next to the links and joints
  wrist_joint (revolute, theta [rad]), upper_finger_joint and lower_finger_joint (prismatic, r and r' [m]),
  and the fingertip frames upper_fingertip, lower_fingertip.  Controllers: hand_controllers.yaml.

  The hardware plugin is a placeholder: mock_components/GenericSystem lets the controllers come up without a
  hand (it mirrors commands, not the physics); replace it with the real hand's hardware interface.  That
  interface runs the fingers' position servo of eq 5.1 at its own rate, as pen_sim's hand does (docs/model.md,
  "The hand's joint servo (eq 5.1)"), and adds the commanded efforts of hand_effort_controller to it.
-->
<ros2_control name="pen_hand" type="system">
  <hardware>
    <plugin>mock_components/GenericSystem</plugin>
  </hardware>

  <!-- wrist: torque T [N m] in, theta [rad], theta_dot [rad/s] and the applied T out -->
  <joint name="wrist_joint">
    <command_interface name="effort"/>
    <state_interface name="position"/>
    <state_interface name="velocity"/>
    <state_interface name="effort"/>
  </joint>
  <!-- fingers: force F [N] in (added to the eq 5.1 servo), r [m], r_dot [m/s] and the applied F out -->
  <joint name="upper_finger_joint">
    <command_interface name="effort"/>
    <state_interface name="position"/>
    <state_interface name="velocity"/>
    <state_interface name="effort"/>
  </joint>
  <joint name="lower_finger_joint">
    <command_interface name="effort"/>
    <state_interface name="position"/>
    <state_interface name="velocity"/>
    <state_interface name="effort"/>
  </joint>

  <!-- fingertip force sensors: the force of the pen on the finger, hand frame 2 axes [N] (x, y used) -->
  <sensor name="upper_fingertip_fts">
    <state_interface name="force.x"/>
    <state_interface name="force.y"/>
    <state_interface name="force.z"/>
    <state_interface name="torque.x"/>
    <state_interface name="torque.y"/>
    <state_interface name="torque.z"/>
    <param name="frame_id">upper_fingertip</param>
  </sensor>
  <sensor name="lower_fingertip_fts">
    <state_interface name="force.x"/>
    <state_interface name="force.y"/>
    <state_interface name="force.z"/>
    <state_interface name="torque.x"/>
    <state_interface name="torque.y"/>
    <state_interface name="torque.z"/>
    <param name="frame_id">lower_fingertip</param>
  </sensor>
</ros2_control>
