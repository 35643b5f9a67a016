# ros2_control controllers for a real pen-wiggling hand (issue 12): what pen_controller talks to.
#
#   ros2 run controller_manager ros2_control_node --ros-args --params-file config/ros2_control/hand_controllers.yaml
#   (or your robot's bringup), with the hand's <ros2_control> tags of hand.ros2_control.xml in its robot
#   description.  README, "Pointing pen_controller at a real hand", says which topics pen_estimator and
#   pen_controller need and what they publish.  Not used by the simulation (pen_sim is the hand there).
#
# Topics, as pen_common/ros/graph.py names them:
#   hand_effort_controller          subscribes /hand_effort_controller/commands (std_msgs/Float64MultiArray,
#                                   reliable): [T (N m), F_upper (N), F_lower (N)] in the order of `joints`
#   joint_state_broadcaster         publishes /joint_states (sensor_msgs/JointState): position, velocity,
#                                   effort of the three joints, in the order of `joints` below
#   upper/lower_fingertip_wrench_broadcaster
#                                   publish ~/wrench (geometry_msgs/WrenchStamped); remap each to
#                                   /fingertip/upper/wrench and /fingertip/lower/wrench
#   /tactile/contacts               has no ros2_control broadcaster: the tactile driver publishes it itself

controller_manager:
  ros__parameters:
    # one update per sensor period of the model (timing.sensor_period = 0.01 s); pen_estimator and
    # pen_controller compute one command per sample, so a faster loop only repeats the last command
    update_rate: 100  # Hz

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    hand_effort_controller:
      type: effort_controllers/JointGroupEffortController
    upper_fingertip_wrench_broadcaster:
      type: force_torque_sensor_broadcaster/ForceTorqueSensorBroadcaster
    lower_fingertip_wrench_broadcaster:
      type: force_torque_sensor_broadcaster/ForceTorqueSensorBroadcaster

hand_effort_controller:
  ros__parameters:
    # the order of the command's three entries (pen_common.core.records.JOINT_NAMES)
    joints:
      - wrist_joint
      - upper_finger_joint
      - lower_finger_joint

joint_state_broadcaster:
  ros__parameters:
    # pen_controller reads /joint_states by index, not by name: keep this order
    joints:
      - wrist_joint
      - upper_finger_joint
      - lower_finger_joint
    interfaces:
      - position
      - velocity
      - effort

upper_fingertip_wrench_broadcaster:
  ros__parameters:
    sensor_name: upper_fingertip_fts
    # the force of the pen on the finger, in the hand frame 2's axes (docs/model.md, "Frames and sign conventions")
    frame_id: upper_fingertip

lower_fingertip_wrench_broadcaster:
  ros__parameters:
    sensor_name: lower_fingertip_fts
    frame_id: lower_fingertip
