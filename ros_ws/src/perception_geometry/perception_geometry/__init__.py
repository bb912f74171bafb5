"""Geometry shared by the object detector and the head tracker (pure: no rclpy).

eye_kinematics: the head camera's pose from the neck and torso joints (the iCub URDF);
table_geometry: pixels <-> the table plane; joint_history: joint angles by time stamp.
"""
