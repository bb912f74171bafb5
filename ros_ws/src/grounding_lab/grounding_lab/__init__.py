"""The offline lab: the Jordan P-RNN, its data, training, evaluation and reports.

Pure Python (torch, numpy, scipy, matplotlib); no rclpy. The live ROS node (grounding_net)
uses only the numpy parts of this package.
"""
