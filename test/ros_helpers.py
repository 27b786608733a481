"""Real nodes in real processes, and an in-test rclpy participant on its own domain."""

import itertools
import os
from pathlib import Path
import signal
import subprocess
import sys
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


def fresh_domain_id():
    """A ROS_DOMAIN_ID of this test alone (parallel pytest processes differ by pid), none
    that a process running at the suite's start uses."""
    for _ in range(100):
        domain_id = 1 + (os.getpid() * 13 + next(_domain_counter)) % 100
        if str(domain_id) not in _DOMAINS_IN_USE:
            return domain_id
    raise RuntimeError(f'ROS_DOMAIN_IDs 1-100 are all in use: {sorted(_DOMAINS_IN_USE)}')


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


def stop(process, timeout=15.0):
    """SIGINT the process; returns (exit status, its output)."""
    if process.poll() is None:
        process.send_signal(2)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        abort_showing_stacks(process)
        output, _ = process.communicate()
        pytest.fail(f'process did not stop on SIGINT:\n{output}')
    return process.returncode, output


class Output:
    """Collects a process's output in a thread; can wait for a line."""

    def __init__(self, process):
        self.lines = []
        self.thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self.thread.start()

    def _read(self, process):
        for line in process.stdout:
            self.lines.append(line)

    def wait_for(self, text, timeout=30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return
            time.sleep(0.02)
        pytest.fail(f'no {text!r} within {timeout} s:\n' + ''.join(self.lines))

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

    def spin_until(self, predicate, timeout, what='condition'):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.05)
        if not predicate():
            pytest.fail(f'timed out after {timeout} s waiting for {what}')

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, service_type, name, request, timeout=10.0):
        client = self.node.create_client(service_type, name)
        self.spin_until(lambda: client.service_is_ready(), timeout, f'service {name}')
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
