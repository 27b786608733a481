"""The common ``main()`` of the nodes: init, spin, clean shutdown on Ctrl-C or SIGTERM."""

import gc
import os
import signal
import sys
import time

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

from multileg_ros.ros.teardown import arm_exit_deadline
from multileg_ros.ros.wait_set_executor import WaitSetExecutor

# Wall seconds the middleware gets to tear a process's nodes down once their outputs are
# finished (a normal teardown takes 0.1-0.4 s).
TEARDOWN_LIMIT_WALL = 3.0
# The words of the line a process prints when that limit ends it (tests and probes look for it).
TEARDOWN_CUT_SHORT = 'had not finished deleting the DDS participant'
# Wall seconds a process waits, in all, for its readers to acknowledge what its nodes
# published before it tears them down: at the end of its run, and after SIGINT or SIGTERM.
DRAIN_LIMIT_WALL = 5.0
STOP_DRAIN_LIMIT_WALL = 1.0
# What a publish raises when the middleware refuses the message: Fast DDS does, now and then,
# for a reliable writer whose reader has just gone (its process stopped).
PublishRefused = _rclpy.RCLError
# The words of the warning a node logs then (tests look for it).
PUBLISH_REFUSED = 'the middleware refused'
# Timers that pace work in wall time, whatever use_sim_time says.
STEADY_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)


def _event_callbacks(kind):
    """rclpy's ``PublisherEventCallbacks`` or ``SubscriptionEventCallbacks`` (``kind``), with
    no default handlers."""
    try:
        from rclpy import event_handler as events
    except ImportError:  # Humble
        from rclpy import qos_event as events
    return getattr(events, f'{kind}EventCallbacks')(use_default_callbacks=False)


def publisher_without_event_handlers(node, msg_type, topic, qos):
    """``node.create_publisher`` without rclpy's default QoS-event handlers.

    Each default handler is one more entity for the executor to wait on, for events these
    publishers have no use for.  A subscriber with an incompatible QoS still hears of it from
    its own side.
    """
    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=_event_callbacks('Publisher'))


def subscription_without_event_handlers(node, msg_type, topic, callback, qos, **options):
    """``node.create_subscription`` without rclpy's default QoS-event handlers (see
    :func:`publisher_without_event_handlers`; a publisher with an incompatible QoS hears of
    it from its own side)."""
    return node.create_subscription(msg_type, topic, callback, qos,
                                    event_callbacks=_event_callbacks('Subscription'),
                                    **options)


def drop_parameter_event_handlers(node):
    """Remove the default QoS-event handlers rclpy gives a node's ``/parameter_events``
    publisher (two more entities for every turn of the executor)."""
    for publisher in node.publishers:
        if publisher.topic_name == '/parameter_events':
            for handler in list(publisher.event_handlers):
                node.remove_waitable(handler)
                handler.destroy()
            publisher.event_handlers = []


class PolledCallbackGroup(CallbackGroup):
    """Entities that rclpy's Python executors never wait on: their node takes from them
    itself, with :func:`take_held`, when it wants to.

    A subscription in this group costs the executor nothing per message, however fast the
    messages come; they wait in the reader's history (its QoS depth) until taken.
    """

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        """Never: the node takes from these entities itself."""
        return False

    def ending_execution(self, entity):
        pass


def take_held(subscription, limit):
    """Take up to ``limit`` messages that ``subscription``'s reader already holds, oldest
    first, without waiting (the call rclpy's executor and ``wait_for_message`` make)."""
    for _ in range(limit):
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return
        yield taken[0]


def may_answer(publisher, tick_ns, answered_ns):
    """Whether a lock-step driver answers the tick of ``tick_ns`` now: at once when it follows
    ``answered_ns``, the last tick answered (``None``: none yet); else (the first, one asked
    again, a simulator reset or started anew) once ``publisher``, its ``link_forces``, has a
    reader, which an answer published before it matched would miss."""
    return ((answered_ns is not None and tick_ns > answered_ns)
            or publisher.get_subscription_count() > 0)


START_ERRORS = (ValueError, KeyError, FileNotFoundError, InvalidParameterValueException,
                ParameterException)


EXECUTOR_VARIABLE = 'MULTILEG_ROS_EXECUTOR'
EXECUTORS = ('wait-set', 'single', 'events')


def make_executor(context=None, kind=None):
    """The executor the nodes spin on:
    :class:`~multileg_ros.ros.wait_set_executor.WaitSetExecutor`, one wait set over the nodes'
    entities, built when they change.

    ``kind`` (or the environment variable ``MULTILEG_ROS_EXECUTOR``) may also be ``'single'``
    for rclpy's single-threaded executor, which rebuilds its wait set at every turn, or
    ``'events'`` for rclpy's experimental events executor where the installation has it
    (under it sim_node's timer and subscription callbacks stopped for good in some runs, and
    a gait_node spun in ``executor.shutdown()`` after SIGINT): both kept for the benchmark's
    side-by-side rows only.
    """
    kind = kind or os.environ.get(EXECUTOR_VARIABLE, 'wait-set')
    if kind == 'wait-set':
        return WaitSetExecutor(context=context)
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    elif kind != 'single':
        raise ValueError(f'{EXECUTOR_VARIABLE} must be one of {", ".join(EXECUTORS)}, '
                         f'got {kind!r}')
    return SingleThreadedExecutor(context=context)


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
        # Once a stop was asked for, the process is on its way out, and a second signal (a
        # user's second Ctrl-C, a supervisor's SIGTERM after SIGINT) must not turn its clean
        # exit into death by signal: ignored, since the interpreter's finalization resets
        # Python-level handlers to the default but leaves an ignored signal ignored.
        for number, handler in self.previous.items():
            signal.signal(number, signal.SIG_IGN if self.requested else handler)
        return False

    def _on_signal(self, number, frame):
        self.requested = True


def run_nodes(node_classes, args=None, until=None):
    """Run nodes in this process on one executor until SIGINT, SIGTERM or ``until(nodes)``.

    ``node_classes`` are node classes, or callables that make a node (their ``NODE_NAME``
    names them in an error), called in order once ROS is initialised.

    A node that cannot start (bad parameters, missing configuration) is reported in one line
    on stderr with exit status 2; a normal end, SIGINT and SIGTERM give 0.  This is a
    process's main: once its nodes' outputs are finished, the process exits within
    ``TEARDOWN_LIMIT_WALL`` seconds, whatever the middleware does (see ``_end``).
    """
    with StopRequest() as stop:
        # rclpy.init() is a context manager from Kilted on; on Humble and Jazzy it returns None.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            return _spin(node_classes, until, stop)
        except ExternalShutdownException:
            return 0
        finally:
            rclpy.try_shutdown()


def _spin(node_classes, until, stop):
    nodes = []
    try:
        for node_class in node_classes:
            nodes.append(node_class())
    except START_ERRORS as error:
        name = getattr(node_class, 'NODE_NAME', node_class.__name__)
        print(f'{name}: error: {error}', file=sys.stderr)
        _end(nodes, 2)
        return 2
    executor = make_executor()
    for node in nodes:
        drop_parameter_event_handlers(node)
        executor.add_node(node)
    # What start-up made lives until the end: out of the cyclic collector's sight, so that
    # its full passes stay short while the nodes publish at high rates.
    gc.freeze()
    status = 1  # should the loop raise
    try:
        while not stop.requested and not (until is not None and until(nodes)):
            executor.spin_once(timeout_sec=0.1)
        drain(nodes, STOP_DRAIN_LIMIT_WALL if stop.requested else DRAIN_LIMIT_WALL)
        status = 0
    finally:
        for node in nodes:
            executor.remove_node(node)
        _end(nodes, status)
        executor.shutdown()
    return 0


def drain(nodes, limit_s):
    """Wait until the readers of the nodes' publishers (``/parameter_events`` aside) have
    acknowledged every message published, at most ``limit_s`` wall seconds in all: a
    recording then holds a driver's last command and sim_node's last state, also after
    Ctrl-C."""
    deadline = time.monotonic() + limit_s
    for node in nodes:
        for publisher in node.publishers:
            if publisher.topic_name != '/parameter_events':
                remaining = max(0.0, deadline - time.monotonic())
                publisher.wait_for_all_acked(Duration(seconds=remaining))


def _end(nodes, status):
    """Let each node finish its outputs, then destroy the nodes within a deadline.

    A node may define ``finish()`` for work that must complete before it goes (the bag
    recorder closes its bag there).  What follows is the middleware's: should it still run
    :data:`TEARDOWN_LIMIT_WALL` seconds later, the process exits with ``status`` and says
    why (:mod:`multileg_ros.ros.teardown`).
    """
    for node in nodes:
        if hasattr(node, 'finish'):
            node.finish()
    names = ', '.join(node.get_name() for node in nodes) or 'node'
    arm_exit_deadline(
        TEARDOWN_LIMIT_WALL, status,
        f'[WARN] [{names}]: the middleware {TEARDOWN_CUT_SHORT} '
        f'{TEARDOWN_LIMIT_WALL:g} s after the run ended (a known Fast DDS wait while a '
        f'discovery callback runs); the outputs are complete; exiting with status {status}')
    for node in nodes:
        node.destroy_node()
