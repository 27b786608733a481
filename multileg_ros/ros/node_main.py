"""The common ``main()`` of the nodes: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

import gc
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
    """Run one node until shutdown, or until ``until(node)`` is true (see :func:`run_nodes`)."""
    return run_nodes((node_class,), args,
                     None if until is None else (lambda nodes: until(nodes[0])))


def run_nodes(node_classes, args=None, until=None):
    """Run nodes in this process on one executor until shutdown, or ``until(nodes)``.

    A node that cannot start (bad parameters, missing configuration) is reported in one line
    on stderr with exit status 2; a normal end, Ctrl-C and SIGTERM give 0.
    """
    try:
        with rclpy.init(args=args):
            nodes = []
            try:
                for node_class in node_classes:
                    nodes.append(node_class())
            except START_ERRORS as error:
                name = getattr(node_class, 'NODE_NAME', node_class.__name__)
                print(f'{name}: error: {error}', file=sys.stderr)
                for node in nodes:
                    node.destroy_node()
                return 2
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            # What start-up made lives until the end: out of the cyclic collector's sight, so
            # that its full passes stay short while the nodes publish at high rates.
            gc.freeze()
            try:
                while rclpy.ok() and not (until is not None and until(nodes)):
                    executor.spin_once(timeout_sec=0.1)
                if rclpy.ok():
                    for node in nodes:
                        if hasattr(node, 'drain'):
                            node.drain()
            finally:
                for node in nodes:
                    executor.remove_node(node)
                    node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0
