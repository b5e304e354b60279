# Copyright 2026 The dftc_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The ROS 2 nodes: thin adapters between topics and the core.

Imported as a node's executable, before the half second of imports of its module: a Ctrl-C
in that time ends the process at once and quietly (the default action, as for SIGTERM),
instead of a KeyboardInterrupt traceback out of some import; ``ros.runner.run_node`` keeps
it so until ``rclpy.init`` installs rclpy's handlers.
"""

# Only built-in modules here, which load in microseconds (``signal`` would first build its
# enums: a SIGINT in that time was a traceback); ``_signal.signal`` raises off the main thread.
import sys as _sys

import _signal

if (_sys.argv and _sys.argv[0].rsplit('/', 1)[-1] in
        ('lgvi_plant', 'fts_controller', 'trajectory_publisher', 'rotorpy_plant')):
    try:
        _signal.signal(_signal.SIGINT, _signal.SIG_DFL)
    except ValueError:      # not the main thread: leave the signals to that thread's owner
        pass
