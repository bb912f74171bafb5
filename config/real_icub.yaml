# The real iCub (scripts/run_graph.sh --robot real; docs/real_icub.md): layered on
# config/graph.yaml, with icub_real_adapter in the bridge's place. The driver's names are those
# the robot's yarprobotinterface gives controlBoard_nws_ros2 and frameGrabber_nws_ros2.
/**/icub_real_adapter:
  ros__parameters:
    driver_prefix: /icub/control                   # the control board's msgs_name
    driver_joint_states: /icub/joint_states_raw    # its topic_name
    driver_image: /icub/cam/right/image            # the frame grabber's topic_name
    driver_camera_info: /icub/cam/right/camera_info
    driver_timeout: 30.0
    # POSITION: each set-point is a move at the speed that takes move_time (the harness sets
    # it to two thirds of the network's step). POSITION_DIRECT is opt-in, each set-point then
    # at most max_step from where the joint was last measured.
    mode: POSITION
    max_speed: 1.0
    max_step: 0.05
