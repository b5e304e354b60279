"""dftc_ros: discrete-time finite-time-stable position tracking control for ROS 2 Jazzy."""
