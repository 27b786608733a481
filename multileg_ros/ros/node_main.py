"""The common ``main()`` of the nodes: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

import gc
import signal
import sys

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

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


class StopRequest:
    """SIGINT and SIGTERM as a flag that the spin loop reads.

    rclpy's own handlers shut the context down at once and, for SIGINT, raise
    KeyboardInterrupt wherever Python happens to be, also inside a callback that the C++
    events executor is running (which aborts the process) or in a timer about to publish on
    the dead context.  Here a signal only asks the loop to stop; the nodes are destroyed and
    the context shut down after the callback in progress has returned.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = False
        self.previous = {}

    def __enter__(self):
        for number in self.SIGNALS:
            self.previous[number] = signal.signal(number, self._on_signal)
        return self

    def __exit__(self, *exc_info):
        for number, handler in self.previous.items():
            signal.signal(number, handler)
        return False

    def _on_signal(self, number, frame):
        self.requested = True


def run_nodes(node_classes, args=None, until=None):
    """Run nodes in this process on one executor until SIGINT, SIGTERM or ``until(nodes)``.

    A node that cannot start (bad parameters, missing configuration) is reported in one line
    on stderr with exit status 2; a normal end, SIGINT and SIGTERM give 0.
    """
    with StopRequest() as stop:
        try:
            with rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO):
                return _spin(node_classes, until, stop)
        except ExternalShutdownException:
            return 0


def _spin(node_classes, until, stop):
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
    # What start-up made lives until the end: out of the cyclic collector's sight, so that
    # its full passes stay short while the nodes publish at high rates.
    gc.freeze()
    try:
        while not stop.requested and not (until is not None and until(nodes)):
            executor.spin_once(timeout_sec=0.1)
        if not stop.requested:
            for node in nodes:
                if hasattr(node, 'drain'):
                    node.drain()
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
    return 0
