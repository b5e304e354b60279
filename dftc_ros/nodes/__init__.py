"""The three ROS 2 nodes: thin adapters between topics and the core.

Imported as a node's executable, before the half second of imports of its module: a Ctrl-C
in that time ends the process at once and quietly (the default action, as for SIGTERM),
instead of a KeyboardInterrupt traceback out of some import; ``ros.runner.run_node`` keeps
it so until ``rclpy.init`` installs rclpy's handlers.
"""

import os as _os
import signal as _signal
import sys as _sys
import threading as _threading

if (_os.path.basename(_sys.argv[0] if _sys.argv else '') in
        ('lgvi_plant', 'fts_controller', 'trajectory_publisher')
        and _threading.current_thread() is _threading.main_thread()):
    _signal.signal(_signal.SIGINT, _signal.SIG_DFL)
