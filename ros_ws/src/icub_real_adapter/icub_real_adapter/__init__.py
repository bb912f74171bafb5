"""icub_real_adapter: the graph's robot topics on a real iCub driven by yarp-devices-ros2."""
