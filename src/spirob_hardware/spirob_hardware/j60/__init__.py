"""DEEP Robotics J60 tendon actuators: wire protocol, bus exchanges, driver core, emulator.

`protocol` is pure; `bus`, `driver` and `emulator` need python-can; nothing here imports ROS
(the lifecycle node is spirob_hardware.j60_driver_node).
"""
