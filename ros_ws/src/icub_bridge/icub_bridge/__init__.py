"""Bridge between the PyBullet iCub simulation and ROS 2 topics (the paper's iCub Module)."""
