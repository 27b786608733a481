"""The ROS 2 side: the nodes, message conversion, parameters, the bag recorder and reader."""
