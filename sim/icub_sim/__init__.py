"""PyBullet world of the simulated iCub: robot, table, tools and head camera. No ROS here."""

from . import quiet  # noqa: E402,F401  (imports PyBullet without its banner, before any module here does)
