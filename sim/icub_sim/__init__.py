"""PyBullet world of the simulated iCub: robot, table, tools and head camera. No ROS here."""
