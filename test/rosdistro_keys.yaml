# The rosdistro snapshot's rules for the keys test_rosdep_keys.py checks (written by
# python test/test_rosdep_keys.py from shared/rosdistro; do not edit).
released:
- ament_flake8
- ament_pep257
- builtin_interfaces
- diagnostic_msgs
- geometry_msgs
- nav_msgs
- rcl_interfaces
- rclpy
- rosgraph_msgs
- std_msgs
- std_srvs
- trajectory_msgs
rules:
  mcap-ros2-support:
    debian:
      pip:
        packages:
        - mcap-ros2-support
    ubuntu:
      pip:
        packages:
        - mcap-ros2-support
  python3-hypothesis:
    debian:
    - python3-hypothesis
    ubuntu:
    - python3-hypothesis
  python3-matplotlib:
    debian:
    - python3-matplotlib
    ubuntu:
    - python3-matplotlib
  python3-numpy:
    debian:
    - python3-numpy
    ubuntu:
    - python3-numpy
  python3-pytest:
    debian:
    - python3-pytest
    ubuntu:
    - python3-pytest
  python3-rosbags-pip:
    debian:
      pip:
        packages:
        - rosbags
    ubuntu:
      pip:
        packages:
        - rosbags
  python3-yaml:
    debian:
    - python3-yaml
    ubuntu:
    - python3-yaml
snapshot: 8468e88ccd523427f9131e39d2af0938f1c298b2
