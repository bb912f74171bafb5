"""Record the graph's topics to MCAP and replay them: ROS 2 schemas, CDR, the recorded timing."""
