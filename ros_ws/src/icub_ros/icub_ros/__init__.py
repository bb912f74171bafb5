"""The shared ROS 2 layer of the project.

Every node and client takes its QoS profiles, message conversions, stamps, installed paths
and entry-point handling from here, so that a rule (REP-2003 QoS, how a bad image is refused)
is written once. Pure helpers (conversions) import message types but not rclpy's node API.
"""
