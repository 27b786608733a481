"""The suite's helpers, one home for each: the ``multileg`` command as a user types it, real
nodes in real processes, lock-step recordings, bags read back, and an in-test rclpy participant
on its own domain."""

import atexit
import functools
import itertools
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import pytest

from multileg_ros.cli.processes import parameter_arguments, ros_environment


def scripts_directory():
    """Where the package's console scripts are: beside this Python (a virtual environment),
    else in ``<prefix>/lib/multileg_ros`` of the first ``AMENT_PREFIX_PATH`` entry that has
    them (a colcon install, as ``colcon test`` runs the suite)."""
    beside = Path(sys.executable).parent
    if (beside / 'sim_node').exists():
        return beside
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'lib' / 'multileg_ros'
        if prefix and (candidate / 'sim_node').exists():
            return candidate
    return beside


BIN = scripts_directory()
_domain_counter = itertools.count()


def domains_in_use():
    """The ROS_DOMAIN_IDs of processes that were running when the suite started (a node a user
    or an earlier run left running would be heard by the tests on its domain)."""
    in_use = set()
    for environ in Path('/proc').glob('[0-9]*/environ'):
        try:
            variables = environ.read_bytes().split(b'\0')
        except OSError:
            continue
        for variable in variables:
            if variable.startswith(b'ROS_DOMAIN_ID='):
                in_use.add(variable[len(b'ROS_DOMAIN_ID='):].decode(errors='replace'))
    return in_use


_DOMAINS_IN_USE = domains_in_use()


def fresh_domain_id(count=1):
    """A ROS_DOMAIN_ID of this test alone (with ``count``, the first of that many in a row, as
    ``multileg demo --domain-id`` takes one per gait), none that a process running at the
    suite's start uses.  The workers of one ``pytest -n`` run draw from disjoint ranges of
    1-100; separate pytest runs differ by pid."""
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[len('gw'):])
    span = 100 // int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    lowest = 1 + worker * span
    for _ in range(span):
        first = lowest + (os.getpid() * 13 + next(_domain_counter)) % (span - count + 1)
        if not any(str(domain_id) in _DOMAINS_IN_USE for domain_id in range(first, first + count)):
            return first
    raise RuntimeError(f'no {count} free ROS_DOMAIN_ID(s) in a row in {lowest}-{lowest + span - 1}'
                       f' (in use: {sorted(_DOMAINS_IN_USE)})')


# Every process a test starts, so that one left running by a failed test is ended.
STARTED = []


def start_console_script(name, parameters, domain_id, extra_args=(), extra_env=None):
    """Start an installed console script the way a user types it (``extra_env``: variables
    set on top of the test's environment)."""
    executable = BIN / name
    assert executable.exists(), f'{executable} is not installed'
    command = [str(executable)] + parameter_arguments(parameters) + list(extra_args)
    return start_process(command, domain_id, extra_env)


def start_process(command, domain_id, extra_env=None):
    """Start ``command`` on ``domain_id``, its output collected as text."""
    # A process that hangs can be asked where: SIGABRT prints every thread's Python stack.
    env = dict(ros_environment(domain_id), PYTHONFAULTHANDLER='1', **(extra_env or {}))
    process = subprocess.Popen(command, env=env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    STARTED.append(process)
    return process


def abort_showing_stacks(process):
    """End a process that did not exit, first having it print where its threads are
    (faulthandler on SIGABRT), then killing it if that did not end it."""
    process.send_signal(signal.SIGABRT)
    try:
        process.wait(10.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def kill_showing_stacks(process, output):
    """:func:`abort_showing_stacks`; returns the output that ``output`` collected."""
    abort_showing_stacks(process)
    return output.text()


def kill_leftovers():
    """Kill what a test started and left running (it failed before stopping it)."""
    while STARTED:
        process = STARTED.pop()
        if process.poll() is None:
            process.kill()
            process.wait()


def stop(process, timeout=15.0, output=None):
    """SIGINT the process; returns (exit status, its output).  ``output``: the
    :class:`Output` that collects it, where one does."""
    if process.poll() is None:
        process.send_signal(2)
    try:
        if output is None:
            text, _ = process.communicate(timeout=timeout)
        else:
            process.wait(timeout)
            text = output.text()
    except subprocess.TimeoutExpired:
        abort_showing_stacks(process)
        text = process.communicate()[0] if output is None else output.text()
        pytest.fail(f'process did not stop on SIGINT:\n{text}')
    return process.returncode, text


class Output:
    """Collects a process's output in a thread; can wait for a line."""

    def __init__(self, process):
        self.lines = []
        self.thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self.thread.start()

    def _read(self, process):
        for line in process.stdout:
            self.lines.append(line)

    def has(self, text):
        """Whether a line so far holds ``text``."""
        return any(text in line for line in list(self.lines))

    def wait_for(self, text, timeout=30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.has(text):
                return
            time.sleep(0.02)
        pytest.fail(f'no {text!r} within {timeout} s:\n' + ''.join(self.lines))

    def text_so_far(self):
        """The lines collected so far, the process still running."""
        return ''.join(list(self.lines))

    def text(self):
        self.thread.join(10.0)
        return ''.join(self.lines)


class Participant:
    """An rclpy node in the test process, on the given domain."""

    def __init__(self, domain_id, name='test_participant'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients = {}

    def spin_until(self, predicate, timeout, what='condition'):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.05)
        if not predicate():
            pytest.fail(f'timed out after {timeout} s waiting for {what}')

    def publish_until(self, publisher, message, heard, timeout, what, period=0.1):
        """Publish ``message`` every ``period`` seconds until ``heard()`` is true: the other
        side shows it has heard (a line it logs, a message it answers with).  A match seen
        from this side alone does not tell that the other side has matched this writer yet."""
        deadline = time.monotonic() + timeout
        while not heard():
            if time.monotonic() >= deadline:
                pytest.fail(f'timed out after {timeout} s publishing until {what}')
            publisher.publish(message)
            next_publish = time.monotonic() + period
            while not heard() and time.monotonic() < next_publish:
                self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def client(self, service_type, name, timeout=10.0):
        """This participant's one client of the service ``name``, ready (made once: a test
        that makes its clients before the part it times keeps discovery out of it)."""
        if name not in self.clients:
            self.clients[name] = self.node.create_client(service_type, name)
        client = self.clients[name]
        self.spin_until(lambda: client.service_is_ready(), timeout, f'service {name}')
        return client

    def call(self, service_type, name, request, timeout=10.0, resend_after=None):
        """The answer of ``name`` to ``request``.  ``resend_after`` [s]: a request that
        changes nothing (a query, a refused request) is sent again while no answer has come
        for that long: the first answer of a new client can be lost while the server's reply
        writer has not yet matched its reader, which ``service_is_ready`` does not show."""
        client = self.client(service_type, name, timeout)
        if resend_after is not None:
            deadline = time.monotonic() + timeout
            while True:
                future = client.call_async(request)
                wait_until = min(time.monotonic() + resend_after, deadline)
                while not future.done() and time.monotonic() < wait_until:
                    self.executor.spin_once(timeout_sec=0.02)
                if future.done():
                    return future.result()
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    pytest.fail(f'timed out after {timeout} s waiting for answer of {name}')
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f'answer of {name}')
        return future.result()

    def set_parameters(self, node_name, **values):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        request = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(SetParameters, f'/{node_name}/set_parameters', request).results

    def get_parameter(self, node_name, name):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        response = self.call(GetParameters, f'/{node_name}/get_parameters',
                             GetParameters.Request(names=[name]))
        return parameter_value_to_python(response.values[0])

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def multileg(*args, timeout=600):
    """Run the installed ``multileg`` command with ``args``; its completed process (text)."""
    return subprocess.run([str(BIN / 'multileg'), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


@functools.lru_cache(maxsize=None)
def paper_reproduction():
    """``multileg reproduce`` with every default, run once per session for every test that
    reads it (none changes it): its completed process and its output directory."""
    out = Path(tempfile.mkdtemp(prefix='multileg_reproduce_'))
    atexit.register(shutil.rmtree, out, ignore_errors=True)
    return multileg('reproduce', '--out', out), out


def start_multileg(*args):
    """Start ``multileg args`` in a session of its own (its output merged, as text)."""
    process = subprocess.Popen([str(BIN / 'multileg'), *map(str, args)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    STARTED.append(process)
    return process


def finish(process, timeout):
    """Wait for a process to end by itself (stopping it on failure); returns its output."""
    try:
        return process.communicate(timeout=timeout)[0]
    except BaseException:
        stop(process)
        raise


def start_recorder(output, domain_id, **parameters):
    """bag_recorder writing to ``output``."""
    return start_console_script('bag_recorder', {'output': str(output), **parameters},
                                domain_id)


def lock_step_recording(bag, domain_id, label, duration, perturbation, driver,
                        driver_parameters, steps_per_command=5, sim_parameters=None,
                        recorder=None):
    """A lock-step bag of sim_node driven by ``driver`` (gait_node or controller_node);
    returns sim_node's and the driver's output.  ``recorder``: the command of another
    recorder (given the bag's path and its domain), in place of bag_recorder."""
    if recorder is None:
        recorder = start_recorder(bag, domain_id, label=label, use_sim_time=True)
    else:
        recorder = start_process([*recorder, str(bag)], domain_id)
    sim = start_console_script('sim_node', {
        'lock_step': True, 'duration': duration, 'steps_per_command': steps_per_command,
        'publish_rate': 100.0 / steps_per_command, 'wait_for_subscribers': 1,
        'perturbation': perturbation, **(sim_parameters or {})}, domain_id)
    driving = start_console_script(driver, {'lock_step': True, **driver_parameters},
                                   domain_id)
    try:
        sim_output = finish(sim, 300)
    finally:
        driver_status, driver_log = stop(driving)
        recorder_status, recorder_log = stop(recorder)
    assert (sim.returncode, driver_status, recorder_status) == (0, 0, 0), (
        sim_output + driver_log + recorder_log)
    return sim_output, driver_log


def gait_recording(directory, domain_id, gait, duration, perturbation, steps_per_command=5):
    """A lock-step bag ``directory/gait`` of ``gait``; returns the bag and sim_node's output."""
    bag = directory / gait
    sim_output, _ = lock_step_recording(bag, domain_id, gait, duration, perturbation,
                                        'gait_node', {'gait': gait}, steps_per_command)
    return bag, sim_output


def read_bag(path):
    """``{topic: [(log time, message)]}`` with rosbags (the Kilted type store)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_KILTED)
    messages = {}
    with Reader(path) as reader:
        for connection, timestamp, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            messages.setdefault(connection.topic, []).append((timestamp, msg))
    return messages


def recorder_counts(log):
    """``{topic: messages}`` from the line bag_recorder prints when it has closed its bag."""
    import re
    closed = re.search(r'\[bag_recorder\] closed \S+ \((.*)\)$', log, re.M)
    assert closed, f'bag_recorder did not say it closed its bag:\n{log}'
    return {topic: int(count) for topic, count in
            (item.rsplit(': ', 1) for item in closed.group(1).split(', ') if item)}


def bag_counts(path):
    """``{topic: messages}`` of a bag, as its metadata gives them."""
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        return {connection.topic: connection.msgcount for connection in reader.connections}
