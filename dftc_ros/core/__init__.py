"""
The maths of dftc_ros: laws, plant, trajectories, metrics. Imports only stdlib and numpy.

No module below this package imports rclpy (test/test_core_isolation.py checks it), so the
core runs, and is tested, without ROS.
"""
