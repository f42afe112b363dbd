"""The rosbridge robot emulator: a rosbridge v2 server that plays the robot with the simulator."""
