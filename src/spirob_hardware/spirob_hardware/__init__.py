"""SpiRob hardware: DEEP Robotics J60 CAN driver and emulator, marker camera tracking and joint reconstruction, command player."""
