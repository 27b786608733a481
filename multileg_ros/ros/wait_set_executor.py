"""The nodes' executor: one wait set over their entities, built when they change, not per turn.

rclpy's single-threaded executor gathers every entity of every node, enters each handle,
allocates a wait set (and, with a timeout, a timer) and wraps every ready callback in a
task, at every turn.  :class:`WaitSetExecutor` keeps the entities and a wait set of their
size from one turn to the next and rebuilds them only when a node makes or destroys an entity
(a node wakes its executor then) or a node comes or goes.  A turn clears the wait set, adds
the entities, waits with the timeout given (no timer is made for it) and runs what is ready
in rclpy's order: tasks in progress, then per node its timers, subscriptions, guard
conditions, clients and services, and the waitables (QoS events, action servers).  A message
published in this process is in its reader at once: so before it waits, a turn takes what
the plain subscriptions' readers already hold, and only if they hold nothing, or after
``TAKE_TURNS`` such turns in a row, does it wait on the wait set.  While messages drive the
turns (a lock-step run: one on nearly every turn, a request now and then), a turn waits on
the timers, subscriptions and guard conditions alone, and on the services, clients and
waitables too at least every ``FULL_WAIT_WALL`` seconds; any other turn waits on them all.  Each
callback that is a plain function is taken and called by the turn itself; any other (a
coroutine function, a timer that wants its ``TimerInfo``, a client's response, a waitable) is
taken and run by rclpy's own ``_take_*`` (and, on Humble, ``_execute_*``) methods of this
distribution, whose coroutine runs at once and becomes a task only if it awaits something.

It serves what the nodes of this package have (timers, subscriptions, services, the parameter
services) and what rclpy attaches to a node (guard conditions, waitables such as an action
server), on one thread.  Entities of a callback group that refuses them
(:class:`multileg_ros.ros.node_main.PolledCallbackGroup`) are not waited on, as in rclpy.
This module is the one place that reaches into rclpy's internals (``_rclpy.WaitSet``, which
rclpy's ``wait_for_message`` uses, and the executor's ``_take_*``); the suite holds it on
each distribution.
"""

import inspect
import time

from rclpy import exceptions
from rclpy.executors import Executor, ExternalShutdownException, ShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Task

__all__ = ['WaitSetExecutor']

_FOREVER = -1
# Humble's executor takes (``_take_x``) and then executes (``_execute_x``); from Iron on,
# ``_take_x`` returns the coroutine function that does both.
_TAKE_THEN_EXECUTE = hasattr(Executor, '_execute_subscription')
# Kilted's timers raise it when cancelled between the wait and the call; older ones do not.
_TIMER_CANCELLED = getattr(exceptions, 'TimerCancelledError', ())


def _plain(callback, parameters=None):
    """Whether ``callback`` is a plain function taking ``parameters`` positional arguments
    (``None``: any), which a turn can call itself rather than through a coroutine."""
    if callback is None or inspect.iscoroutinefunction(callback):
        return False
    if parameters is None:
        return True
    try:
        return len(inspect.signature(callback).parameters) == parameters
    except (TypeError, ValueError):
        return False


# The kinds of entities in the order rclpy's executor serves them within a node.
KINDS = ('timer', 'subscription', 'guard_condition', 'client', 'service')
TIMER, SUBSCRIPTION, GUARD, CLIENT, SERVICE = range(len(KINDS))
WAITABLE = len(KINDS)


class _Entities:
    """The entities of the executor's nodes at one time, and a wait set of their size.

    ``dispatch`` lists them in rclpy's order (node by node: timers, subscriptions, guard
    conditions, clients, services), each with its kind, its handle's pointer (what the wait
    set reports ready) and whether its callback is a plain function that a turn calls itself
    (the others go through rclpy's ``_take_*`` methods); ``message_dispatch`` the timers,
    subscriptions and guard conditions among them.
    """

    def __init__(self, executor, nodes):
        def waited_on(entities):
            return [e for e in entities if e.callback_group is not None
                    and e.callback_group.can_execute(e)]

        def plain(kind, entity):
            if kind == TIMER:
                return _plain(entity.callback, 0)
            if kind == SUBSCRIPTION:
                # Humble has no callback types: a subscription's callback takes the message.
                callback_type = getattr(entity, '_callback_type', None)
                return _plain(entity.callback) and (callback_type is None
                                                    or callback_type.name == 'MessageOnly')
            return kind == SERVICE and _plain(entity.callback)

        self.dispatch, self.waitables = [], []
        handles = [[] for _ in KINDS]
        for node in nodes:
            for kind, entities in enumerate((node.timers, node.subscriptions, node.guards,
                                             node.clients, node.services)):
                for entity in waited_on(entities):
                    self.dispatch.append((kind, entity.handle.pointer, entity,
                                          plain(kind, entity)))
                    handles[kind].append(entity.handle)
            self.waitables += waited_on(node.waitables)
        handles[GUARD] += [gc.handle for gc in (executor._guard, executor._sigint_gc)
                           if gc is not None]
        self.handles = handles
        self.kinds = [kind for kind in range(len(KINDS)) if handles[kind]]
        self.message_kinds = [kind for kind in self.kinds if kind in (TIMER, SUBSCRIPTION,
                                                                      GUARD)]
        self.message_dispatch = [entry for entry in self.dispatch
                                 if entry[0] in self.message_kinds]
        self.plain_subscriptions = [entity for kind, _, entity, plain in self.dispatch
                                    if kind == SUBSCRIPTION and plain]
        counts = [len(handles[SUBSCRIPTION]), len(handles[GUARD]), len(handles[TIMER]),
                  len(handles[CLIENT]), len(handles[SERVICE]), 0]
        for waitable in self.waitables:
            number = waitable.get_num_entities()
            counts = [counts[0] + number.num_subscriptions,
                      counts[1] + number.num_guard_conditions, counts[2] + number.num_timers,
                      counts[3] + number.num_clients, counts[4] + number.num_services,
                      counts[5] + number.num_events]
        self.wait_set = _rclpy.WaitSet(*counts, executor._context.handle)
        # Services, clients or waitables, which a wait for messages leaves out.
        self.waits_for_more_than_messages = (bool(self.waitables)
                                             or len(self.message_kinds) < len(self.kinds))
        wait_set = self.wait_set
        self.add = (wait_set.add_timer, wait_set.add_subscription,
                    wait_set.add_guard_condition, wait_set.add_client, wait_set.add_service)

    def wait(self, timeout_ns, everything=True):
        """Wait for any entity (``everything`` false: any timer, subscription or guard
        condition); per kind of :data:`KINDS`, the pointers of those ready."""
        wait_set = self.wait_set
        wait_set.clear_entities()
        kinds = self.kinds if everything else self.message_kinds
        for kind in kinds:
            add = self.add[kind]
            for handle in self.handles[kind]:
                add(handle)
        if everything:
            for waitable in self.waitables:
                waitable.add_to_wait_set(wait_set)
        wait_set.wait(timeout_ns)
        ready = [_NOTHING] * len(KINDS)
        for kind in kinds:
            pointers = wait_set.get_ready_entities(KINDS[kind])
            if pointers:
                ready[kind] = set(pointers)
        return ready


_NOTHING = frozenset()
# While a task waits for a future, the wait set is waited on this long [s] at most before the
# task is looked at again (a callback that completes the future wakes the wait at once).
TASK_POLL_WALL = 0.01
# Turns in a row that may serve only messages already in the readers (a publisher of this
# process delivers into them at once) before a turn waits on the wait set, which serves the
# timers, services and waitables.
TAKE_TURNS = 32
# While messages drive the turns, the services, clients and waitables are waited on at least
# this often [s]; the turns between wait on the timers, subscriptions and guard conditions.
FULL_WAIT_WALL = 0.01


class WaitSetExecutor(Executor):
    """A single-threaded executor whose turn costs what is ready, not what the nodes have.

    Use it as rclpy's ``SingleThreadedExecutor``: ``add_node``, ``spin_once``, ``spin``,
    ``create_task``, ``shutdown``.
    """

    def __init__(self, *, context=None):
        super().__init__(context=context)
        self._entities = None
        self._take_turns = 0
        # Whether the last turn served a message, and when the next turn must wait on every
        # entity (time.monotonic).
        self._message_turn = False
        self._full_wait_due = 0.0

    def wake(self):
        """A node made or destroyed an entity, or one came or went: gather them again."""
        self._entities = None
        super().wake()

    def add_node(self, node):
        self._entities = None
        return super().add_node(node)

    def remove_node(self, node):
        self._entities = None
        super().remove_node(node)

    def spin_once(self, timeout_sec=None):
        """Run what is ready, waiting up to ``timeout_sec`` seconds for it (``None``: until
        something is)."""
        if self._is_shutdown:
            return
        # Tasks in progress go first; then what is ready now is served without waiting, or,
        # while tasks only wait for what a callback will bring, waited for a short while.
        progress, waiting = self._run_tasks()
        if progress:
            timeout_sec = 0.0
        elif waiting:
            timeout_sec = TASK_POLL_WALL if timeout_sec is None or timeout_sec < 0 else min(
                timeout_sec, TASK_POLL_WALL)
        if self._entities is None:
            self._entities = _Entities(self, self.get_nodes())
        entities = self._entities
        if (self._take_turns < TAKE_TURNS and self._context.ok()
                and self._take_ready(entities)):
            self._take_turns += 1
            self._message_turn = True
            return
        self._take_turns = 0
        timeout_ns = _FOREVER if timeout_sec is None or timeout_sec < 0 else int(
            timeout_sec * 1e9)
        now = time.monotonic()
        everything = (not self._message_turn or now >= self._full_wait_due
                      or not entities.waits_for_more_than_messages)
        if everything:
            self._full_wait_due = now + FULL_WAIT_WALL
        else:
            until_due_ns = int((self._full_wait_due - now) * 1e9)
            timeout_ns = until_due_ns if timeout_ns < 0 else min(timeout_ns, until_due_ns)
        ready = entities.wait(timeout_ns, everything)
        if self._is_shutdown:
            raise ShutdownException()
        if not self._context.ok():
            raise ExternalShutdownException()
        self._message_turn = bool(ready[SUBSCRIPTION])
        if everything:
            wait_set = entities.wait_set
            for waitable in entities.waitables:
                if waitable.is_ready(wait_set):
                    self._take_and_run(WAITABLE, waitable)
        for kind, pointer, entity, plain in (entities.dispatch if everything
                                             else entities.message_dispatch):
            if pointer not in ready[kind]:
                continue
            if kind == TIMER and not entity.handle.is_timer_ready():
                continue
            if not plain:
                self._take_and_run(kind, entity)
            elif kind == SUBSCRIPTION:
                self._call_subscription(entity)
            elif kind == TIMER:
                self._call_timer(entity)
            else:
                self._call_service(entity)

    @staticmethod
    def _take_ready(entities):
        """Serve the messages already in the plain subscriptions' readers, without waiting:
        whether there were any.

        A message published in this process (walk's tick and command) is in its reader as soon
        as it is published, so a turn that takes it saves the wait of a turn that finds it.
        """
        taken_any = False
        for subscription in entities.plain_subscriptions:
            taken_any |= WaitSetExecutor._call_subscription(subscription)
        return taken_any

    @staticmethod
    def _call_subscription(subscription):
        """Take one message from a plain subscription's reader and call its callback with it;
        whether there was one."""
        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return False
        subscription.callback(taken[0])
        return True

    def _take_and_run(self, kind, entity):
        """Take and run ``entity``'s work with rclpy's methods for ``kind``."""
        name = KINDS[kind] if kind != WAITABLE else 'waitable'
        if _TAKE_THEN_EXECUTE:
            data = entity.take_data() if kind == WAITABLE else getattr(
                self, f'_take_{name}')(entity)
            self._drive(getattr(self, f'_execute_{name}')(entity, data))
        else:
            call = getattr(self, f'_take_{name}')(entity)
            if call is not None:
                self._drive(call())

    @staticmethod
    def _call_timer(timer):
        try:
            timer.handle.call_timer()
        except _TIMER_CANCELLED:
            return
        timer.callback()

    @staticmethod
    def _call_service(service):
        request, header = service.handle.service_take_request(service.srv_type.Request)
        if header is not None:
            service.send_response(service.callback(request, service.srv_type.Response()),
                                  header)

    def _drive(self, coroutine):
        """Run a coroutine; one that awaits becomes a task that later turns resume."""
        try:
            coroutine.send(None)
        except StopIteration:
            return
        task = Task(coroutine, executor=self)
        with self._tasks_lock:
            self._tasks.append((task, None, None))

    def _run_tasks(self):
        """Run the tasks in progress (``create_task``, awaiting callbacks) once each.

        Returns
        -------
        (bool, bool)
            Whether a task finished or a new one was made (the next turn has work at once),
            and whether tasks still wait (for a future that a callback is to complete).
        """
        if not self._tasks:
            # A task made meanwhile by another thread wakes the wait (create_task) and is run
            # by the next turn.
            return False, False
        with self._tasks_lock:
            tasks = [entry for entry in self._tasks if not entry[0].done()]
            self._tasks = tasks
        progress = False
        for task, _, _ in tasks:
            if not task.executing() and not task.done():
                task()
                progress = progress or task.done()
        with self._tasks_lock:
            progress = progress or len(self._tasks) > len(tasks)
            self._tasks = [entry for entry in self._tasks if not entry[0].done()]
            waiting = bool(self._tasks)
        return progress, waiting
