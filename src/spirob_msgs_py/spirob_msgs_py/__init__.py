"""Topic names, QoS profiles and numpy codecs for SpiRob's standard ROS 2 messages and bags."""
