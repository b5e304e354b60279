"""The ROS 2 layer: conversions between messages and core types, parameters, QoS."""
