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

"""The Jazzy ``main()`` of every node: init, spin, clean stop on Ctrl-C, clear start-up errors."""

from __future__ import annotations

import faulthandler
import gc
import signal
import sys
import threading

from dftc_ros.core.errors import DftcError
from dftc_ros.core.monitor import ERROR, WARN
from dftc_ros.core.phase import FINISHED, HEARTBEAT_PERIOD, RunSettings
from dftc_ros.ros import inputs, qos
from dftc_ros.ros.parameters import as_declared_types, changed_settings, startup_values
from nav_msgs.msg import Odometry
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import install_signal_handlers, SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import get_default_context
from std_srvs.srv import Trigger

EXIT_OK, EXIT_FAILED, EXIT_BAD_PARAMETERS = 0, 1, 2
DIAGNOSTICS_PERIOD = 1.0  # s, wall: a plant's status again
LEAVE_AFTER = 0.2  # s, steady: a finished plant leaves odom this long after its last sample


class SelfEnding:
    """
    Mixin of a node that can end its own process: the plants.

    ``finished`` is the future :func:`run_node` waits on; ``odom_pub`` its odometry publisher,
    None after the end of a run (see :meth:`on_heartbeat`); the node keeps ``status``
    ((level, message) last reported), has ``report(level, message)`` and ``act(action)``
    (does what a :class:`dftc_ros.core.phase.PlantRun` call returned), ``run`` (that
    PlantRun), ``command_sub`` and its callback ``on_command``, and ``begin()`` (puts the
    vehicle at its initial state; ``~/reset`` calls it).
    """

    def finish(self, code: int):
        """End the process with exit code ``code`` (once)."""
        if not self.finished.done():
            self.finished.set_result(code)

    def fail(self, message: str):
        """Log and report ``message`` as ERROR, then end the process with exit code 1."""
        self.get_logger().error(message)
        self.report(ERROR, message)
        self.finish(EXIT_FAILED)

    def on_step(self):
        """
        Realtime, on the step timer: take the commands queued since the last step, then step.

        So the step holds the newest command. Taken one an executor wake, a plant starved of
        CPU (a loaded machine) fell behind its command stream and flew commands a backlog
        old: beside one busy process a core the README's realtime rotorpy example climbed
        0.1-0.8 m off its hover setpoint in its first 2 s while the controller asked for
        the least thrust (`test_ros_load.py`); now 1-5 mm. A command still on its way when
        the step comes is taken at the next one.
        """
        try:
            for data, _ in inputs.queued(self.command_sub):
                self.on_command(data)
        finally:  # a message rclpy cannot take (run_node counts it) costs no step
            self.act(self.run.tick(self.now()))

    def on_diagnostics(self):
        """Report the last status again (a /diagnostics heartbeat)."""
        if self.status is not None:
            self.report(*self.status)

    def show(self, status):
        """Log and report ``status`` (level, message) if it is new; never after a failure."""
        if tuple(status) != self.status and not self.finished.done():
            level, message = status
            if level == ERROR:  # rclpy: one severity per call site
                self.get_logger().error(message)
            elif level == WARN:
                self.get_logger().warn(message)
            else:
                self.get_logger().info(message)
            self.report(level, message)

    def watch_parameters(self, build=lambda new: None):
        """
        Check a parameter change as a whole on set, apply it after (``on_settings``).

        ``build(new_settings)`` makes what the change needs (a plant), or raises.
        """
        table, self.change = type(self.settings).table, None

        def check(params):
            result, self.change = changed_settings(self.settings, params, build)
            return result

        def apply(params):
            if self.change is not None:
                (self.settings, built), self.change = self.change, None
                self.on_settings(built)
        self.add_pre_set_parameters_callback(lambda params: as_declared_types(table, params))
        self.add_on_set_parameters_callback(check)
        self.add_post_set_parameters_callback(apply)

    def on_settings(self, built):
        """Apply new settings (already checked) to the run."""
        self.run.settings = RunSettings.of(self.settings)

    def serve(self):
        """Start the steady clock ``wall``, the run's timers and ``~/start``, ``~/reset``."""
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(HEARTBEAT_PERIOD, self.on_heartbeat, clock=self.wall)
        self.create_timer(DIAGNOSTICS_PERIOD, self.on_diagnostics, clock=self.wall)
        self.start_srv = self.create_service(Trigger, '~/start', self.on_start)
        self.reset_srv = self.create_service(Trigger, '~/reset', self.on_reset)

    def on_heartbeat(self):
        """
        Run the run's timer; a finished run leaves odom once its last sample is delivered.

        Delivered: acknowledged by every reader, or sent LEAVE_AFTER ago (Fast DDS asks for
        acknowledgements every 3 s; the controller's ``odom_timeout`` is 0.5 s by default).
        """
        self.on_timer()
        if self.run.phase == FINISHED and self.odom_pub is not None and (
                self.now() - self.run.sent_ns >= LEAVE_AFTER * 1e9
                or self.odom_pub.wait_for_all_acked(Duration())):
            # no publisher is the end of the run to fts_controller (idle, not stale odometry)
            self.destroy_publisher(self.odom_pub)
            self.odom_pub = None

    def now(self) -> int:
        """Return the steady clock, ns: the run's wall time."""
        return self.wall.now().nanoseconds

    def on_timer(self):
        """Publish the initial state while waiting; lockstep: re-send the sample, or time out."""
        self.act(self.run.on_timer(self.now(), self.command_sub.get_publisher_count))

    def on_reset(self, request, response):
        """~/reset: the run again from the initial state at t = 0, as at start-up."""
        self.begin()
        reply = self.run.reset(self.now())
        self.get_logger().info(reply.message)
        return self.answer(reply, response)

    def on_start(self, request, response):
        """~/start: begin the run (for ``autostart: false``)."""
        return self.answer(self.run.start(self.now()), response)

    def answer(self, reply, response):
        """Answer a std_srvs/Trigger with a core reply, then do what the reply asks."""
        response.success, response.message = reply.success, reply.message
        if self.odom_pub is None and self.run.phase != FINISHED:   # a reset after the end
            self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.act(reply.action)
        return response


MAX_DROPPED = 1000  # messages rclpy failed to take before the node gives up
WAKE_PERIOD = 0.25  # s, wall: the longest the loop sleeps without looking at the context
STOP_LIMIT = 1.5  # s, wall: from a stop request to the process's end, whatever hangs


_stop_bound = False  # armed: bound_the_stop arms once, never again


def bound_the_stop():
    """
    End the process, with exit code 1, STOP_LIMIT s from the first call, if it is still there.

    The backstop of a stop that hangs below Python. In one CI run a trajectory_publisher,
    signalled 1 s after its start amid the start-up and discovery of three other nodes, was
    still there 2 s later; over 2,000 runs of the same here never hung, and where it hung was
    not recorded (the test now takes the stacks). Fast DDS has open reports of such hangs,
    e.g. in the destruction of a reader or writer (eProsima/Fast-DDS#6193). faulthandler's
    watchdog is a C thread that needs no GIL: at the limit it prints the stacks of the
    process's Python threads to stderr under ``Timeout (0:00:01.500000)!``, then calls
    ``_exit(1)``. That skips the middleware's clean-up, which a hung middleware would not
    finish either: its shared memory segments stay in /dev/shm (about 0.5 MB each).
    :func:`run_node` disarms it once its clean-up, the middleware's included, is done, before
    the interpreter's own exit. Only from the main thread: :func:`run_node` is a node
    process's main, never to be called inside another program.
    """
    global _stop_bound
    if _stop_bound or threading.current_thread() is not threading.main_thread():
        return
    try:
        faulthandler.dump_traceback_later(STOP_LIMIT, exit=True, file=sys.stderr)
    except (AttributeError, OSError, RuntimeError, ValueError):  # no stderr: no backstop
        return
    _stop_bound = True


class _StopRequests:
    """
    SIGINT/SIGTERM received while the node is being built, before rclpy handles them.

    A Python handler only notes the signal: raising KeyboardInterrupt there (Python's
    default) would unwind whatever the main thread is doing, half-built rclpy objects
    included, which then print "Exception ignored in ... __del__" at exit; and the default
    action (the process ends at once) would leave the DDS participant's shared memory behind.
    rclpy's handlers, installed later, call this one before theirs, so a signal while the
    node spins also arms :func:`bound_the_stop` (when the main thread next runs Python); one
    during the construction leaves that to the clean-up after it, which the backstop bounds.
    """

    def __init__(self):
        self.signals = []
        self.spinning = False
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self.note)

    def note(self, signum, frame):
        self.signals.append(signum)
        if self.spinning:
            bound_the_stop()

    def __bool__(self):
        return bool(self.signals)


def run_node(node_class, name: str, args=None) -> int:
    """
    Build ``node_class(startup)`` and spin it until Ctrl-C, SIGTERM or its ``finished`` future.

    ``startup`` is :func:`~dftc_ros.ros.parameters.startup_values` of the command line
    (``args``, else ``sys.argv``), read before ``rclpy.init``. A node sets ``self.finished``
    (a Future) to an exit code to stop itself, e.g. the plant on a force time-out. A bad
    parameter or parameters file at start-up ends the process with exit code 2 and one line
    naming it, never a traceback. It is a node process's main: a stop that hangs ends the
    process (:func:`bound_the_stop`), so never call it inside another program.
    """
    # Signals, in the order a process meets them: during the imports of a node's module the
    # default action (dftc_ros/nodes/__init__.py: the process ends at once, quietly); from
    # here until the node and its executor are built, noted (``_StopRequests``) and obeyed
    # before the first spin; from then on rclpy's handler, installed only now, which shuts
    # the context down and wakes the executor, so the loop below ends, the node is destroyed
    # and the exit code is 0. No window swallows a signal. From a signal while spinning, or
    # the start of the clean-up, whichever is first, bound_the_stop ends the process
    # STOP_LIMIT s later if it is still there (exit code 1).
    stop = _StopRequests()
    try:
        startup = startup_values(sys.argv if args is None else args, name)
    except DftcError as error:
        return _bad_parameters(name, error)
    if stop:
        return EXIT_OK
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:  # rcl's RCLError: arguments it cannot parse (a params file)
        return _bad_parameters(name, str(error).splitlines()[0])
    context = get_default_context()
    node, executor, code = None, None, EXIT_OK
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
        # rclpy's signal handler triggers the executor's guard condition and shuts the context
        # down, in that order and from another thread: an executor that wakes in between sees
        # the context still up, finds no work and waits again, for ever if nothing else comes
        # (a trajectory_publisher with no /clock hung so after 1 Ctrl-C in 5). A wall timer
        # that does nothing bounds that wait: on its wake-up the executor sees the context
        # down and raises ExternalShutdownException.
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(WAKE_PERIOD, lambda: None, clock=wall)
        install_signal_handlers(SignalHandlerOptions.ALL)
        if stop:  # a signal came while the node was being built
            finished = Future()
            finished.set_result(EXIT_OK)
        dropped, stop.spinning = 0, True
        # spin_once in a loop, not spin_until_future_complete: Jazzy's rclpy adds a done-
        # callback to the future on every iteration of the latter, which leaks about 250
        # bytes a callback (30-44 MiB in a 10-minute soak at 100 Hz). No timeout: with one,
        # rclpy creates a new rcl timer for every wait: a spin_once taking one ready message
        # costs 124-144 µs with timeout_sec=0.5 and 85 µs without, on the benchmark machine
        # (timed in one process, publishing to itself). ``finished`` is only ever set from a
        # callback, after which spin_once returns; Ctrl-C/SIGTERM wake the wait through rclpy's
        # guard condition, or at the latest on the WAKE_PERIOD timer.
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
        bound_the_stop()
        if executor is not None:
            # its guard conditions go before the context, not in Executor.__del__ at exit
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        # the middleware's own teardown (Fast DDS deletes its participant) here, inside the
        # bound, rather than in the interpreter's exit, which the bound does not cover
        context.destroy()
        faulthandler.cancel_dump_traceback_later()
    return code


def _bad_parameters(name: str, error) -> int:
    """Print one line for a bad start-up parameter; return its exit code."""
    text = ' '.join(str(error).split())
    print(text if text.startswith(f'{name}:') else f'{name}: error: {text}', file=sys.stderr,
          flush=True)
    return EXIT_BAD_PARAMETERS
