"""The common ``main()`` of the nodes: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

import sys

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

# Timers that pace work in wall time, whatever use_sim_time says.
STEADY_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)

START_ERRORS = (ValueError, KeyError, FileNotFoundError, InvalidParameterValueException,
                ParameterException)


def make_executor(context=None):
    """rclpy's events executor where the installation has it (much less overhead per
    callback), else the single-threaded executor."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def run_node(node_class, args=None, until=None):
    """Run one node until shutdown, or until ``until(node)`` is true.

    A node that cannot start (bad parameters, missing configuration) is reported in one line
    on stderr with exit status 2; a normal end, Ctrl-C and SIGTERM give 0.
    """
    try:
        with rclpy.init(args=args):
            try:
                node = node_class()
            except START_ERRORS as error:
                print(f'{getattr(node_class, "NODE_NAME", node_class.__name__)}: error: '
                      f'{error}', file=sys.stderr)
                return 2
            executor = make_executor()
            executor.add_node(node)
            try:
                while rclpy.ok() and not (until is not None and until(node)):
                    executor.spin_once(timeout_sec=0.1)
                if rclpy.ok() and hasattr(node, 'drain'):
                    node.drain()
            finally:
                executor.remove_node(node)
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0
