"""The Jazzy ``main()`` of every node: init, spin, clean stop on Ctrl-C, clear start-up errors."""

from __future__ import annotations

import gc
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future

from dftc_ros.core.errors import DftcError
from dftc_ros.ros.parameters import startup_values

EXIT_OK, EXIT_FAILED, EXIT_BAD_PARAMETERS = 0, 1, 2
MAX_DROPPED = 1000  # messages rclpy failed to take before the node gives up


def run_node(node_class, name: str, args=None) -> int:
    """Build ``node_class(startup)`` and spin it until Ctrl-C, SIGTERM or its ``finished`` future.

    ``startup`` is :func:`~dftc_ros.ros.parameters.startup_values` of the command line
    (``args``, else ``sys.argv``), read before ``rclpy.init``. A node sets ``self.finished``
    (a Future) to an exit code to stop itself, e.g. the plant on a force time-out. A bad
    parameter or parameters file at start-up ends the process with exit code 2 and one line
    naming it, never a traceback.
    """
    try:
        startup = startup_values(sys.argv if args is None else args, name)
    except DftcError as error:
        return _bad_parameters(name, error)
    # Ctrl-C: rclpy's own handler shuts the context down and wakes the wait, which ends the
    # loop below; Python's default handler would in addition raise KeyboardInterrupt wherever
    # the main thread happens to be, once inside the constructor of an rclpy Task, whose
    # __del__ then printed a traceback at exit (seen with 15 nodes stopped together).
    signal.signal(signal.SIGINT, lambda signum, frame: None)
    try:
        rclpy.init(args=args)
    except RuntimeError as error:  # rcl's RCLError: arguments it cannot parse (a params file)
        return _bad_parameters(name, str(error).splitlines()[0])
    node, code = None, EXIT_OK
    try:
        node = node_class(startup)
        # Everything built so far (rclpy, numpy, the node) lives as long as the process: move
        # it out of the collector's reach, so that a full collection in the loop scans only
        # what the loop made (a few ms less of pause each time).
        gc.collect()
        gc.freeze()
        finished = getattr(node, 'finished', None) or Future()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        dropped = 0
        # spin_once in a loop, not spin_until_future_complete: Jazzy's rclpy adds a done-
        # callback to the future on every iteration of the latter, which leaks about 250
        # bytes a callback (30-44 MiB in a 10-minute soak at 100 Hz). No timeout: with one,
        # rclpy creates a new rcl timer for every wait: a spin_once taking one ready message
        # costs 124-144 µs with timeout_sec=0.5 and 85 µs without, on the benchmark machine
        # (timed in one process, publishing to itself). ``finished`` is only ever set from a
        # callback, after which spin_once returns, and Ctrl-C/SIGTERM wake the wait through
        # rclpy's guard condition.
        while not finished.done():
            try:
                executor.spin_once()
            except RuntimeError as error:
                # rclpy failed to take a received message inside the executor (seen with 15
                # node processes on 2 cores, docs/reliability.md). While shutting down, end;
                # otherwise one bad sample is an invalid input, not a reason to lose the node.
                if not node.context.ok():
                    break
                dropped += 1
                node.get_logger().error(f'dropped a message rclpy could not take ({dropped} '
                                        f'so far): {error}')
                if dropped >= MAX_DROPPED:
                    code = EXIT_FAILED
                    break
        else:
            code = finished.result()
    except (DftcError, ParameterException) as error:
        code = _bad_parameters(name, error)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
        # stopped while starting: the context went down under the node's construction
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _bad_parameters(name: str, error) -> int:
    """Print one line for a bad start-up parameter; return its exit code."""
    text = ' '.join(str(error).split())
    print(text if text.startswith(f'{name}:') else f'{name}: error: {text}', file=sys.stderr,
          flush=True)
    return EXIT_BAD_PARAMETERS
