# The graph's one configuration: every setting more than one node (or a node and the system
# tests) must agree on. Every node is started with --params-file on this file
# (icub_graph.launch: scripts/run_graph.sh, the demo, the benchmarks, the graph tests), and
# tests/ros_layer/test_graph_config.py fails if a key here is not a parameter the node declares.
# A user's own file can be layered on top: scripts/run_graph.sh --params-file mine.yaml.
# Node sections are /**/<node>, so they reach the nodes in any namespace (__ns:=/robot1).
/**:
  ros__parameters:
    # The one switch for simulated time: true, and every node's clock follows the bridge's
    # /clock (physics time), so timers, timeouts and stamps count simulated seconds
    # (scripts/run_graph.sh --sim-time sets it; docs/recording.md).
    use_sim_time: false
    model: iCubGazeboV2_7      # icub-models robot: simulated by the bridge, the head kinematics of the perception nodes
    table_top_z: -0.12         # m, table top in the robot root frame: where the simulator builds it (icub_sim.world.TABLE_TOP_Z)
    tool_top_height: 0.012     # m above the table: the plane both perception nodes measure tools on

/**/icub_bridge:
  ros__parameters:
    # arm_move_time is not set here: the harness gives the bridge two thirds of the network's
    # step period in force (icub_graph.timing; scripts/run_graph.sh --step-period).
    camera_rate: 15.0          # 30.0 with render_workers: 2 where two free cores allow it (docs/world_and_bridge.md)
    renderer: egl
    render_workers: 1
    joint_state_rate: 100.0

/**/grounding_net:
  ros__parameters:
    # step_period: its one home is the network's runner (grounding_net.runner.RunnerConfig, 0.3 s).
    joint_timeout: 1.0
    feature_timeout: 2.0
