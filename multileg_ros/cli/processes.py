"""Starting and stopping the nodes as child processes, without ros2 launch.

No rclpy here: the children are the nodes' own entry points, started with this Python, so a
virtual environment and a ROS 2 install behave alike.  Children inherit the environment
whole (the ROS wheels need ``LD_LIBRARY_PATH`` and their bootstrap flag to travel together).
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

import yaml

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


def ros_environment(domain_id=None, base=None):
    """The environment for child nodes: discovery kept on this host unless already set."""
    env = dict(os.environ if base is None else base)
    env.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def parameter_arguments(parameters):
    """``--ros-args -p name:=value ...`` for a dict of parameters."""
    args = ['--ros-args']
    for name, value in parameters.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(value)
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


def write_params_file(node_parameters):
    """A temporary ROS parameters file with one ``ros__parameters`` section per node."""
    document = {node: {'ros__parameters': values} for node, values in node_parameters.items()}
    with tempfile.NamedTemporaryFile('w', prefix='multileg_', suffix='.yaml',
                                     delete=False) as stream:
        yaml.safe_dump(document, stream)
    return stream.name


class NodeProcess:
    """One node in a child process.

    Parameters
    ----------
    module : str
        Module with the node's ``main()``, e.g. ``multileg_ros.ros.sim_node``.
    parameters : dict
        ROS parameters passed as ``-p name:=value``.
    extra_args : list of str
        Further arguments after the parameters (e.g. ``--params-file F``).
    node_parameters : dict, optional
        ``{node name: {parameter: value}}`` for a process that hosts several nodes: written
        to a parameters file that is passed as ``--params-file`` and removed once the process
        has ended.
    """

    def __init__(self, module, parameters=None, extra_args=(), env=None, stdout=None,
                 stderr=None, node_parameters=None):
        command = [sys.executable, '-m', module]
        command += parameter_arguments(parameters or {}) + list(extra_args)
        self.params_file = None
        if node_parameters:
            self.params_file = write_params_file(node_parameters)
            command += ['--params-file', self.params_file]
        self.name = module.rsplit('.', 1)[-1]
        self.process = subprocess.Popen(command, env=env or ros_environment(), stdout=stdout,
                                        stderr=stderr, stdin=subprocess.DEVNULL)

    def poll(self):
        return self.process.poll()

    def interrupt(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)

    def wait(self, timeout=None):
        status = self.process.wait(timeout)
        if self.params_file is not None:
            os.unlink(self.params_file)
            self.params_file = None
        return status

    def stop(self, timeout=10.0):
        """SIGINT, then SIGKILL after ``timeout``; returns the exit status."""
        self.interrupt()
        try:
            return self.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.wait()


def stop_all(nodes, timeout=10.0):
    """Interrupt every node once, then wait for each (SIGKILL after ``timeout``); returns
    ``{name: exit status}``."""
    for node in nodes:
        node.interrupt()
    statuses = {}
    for node in nodes:
        try:
            statuses[node.name] = node.wait(timeout)
        except subprocess.TimeoutExpired:
            node.process.kill()
            statuses[node.name] = node.wait()
    return statuses


def wait_for_first_exit(nodes, poll_interval=0.1, deadline=None, until=None):
    """Block until one of ``nodes`` exits and return it; None once ``deadline`` on the
    monotonic clock has passed or ``until()`` is true."""
    while True:
        for node in nodes:
            if node.poll() is not None:
                return node
        if deadline is not None and time.monotonic() > deadline:
            return None
        if until is not None and until():
            return None
        time.sleep(poll_interval)
