"""The ``dftc_sim`` program: runs scenarios offline (core only) or over ROS 2 topics."""
