"""Starting and stopping the nodes as child processes, without ros2 launch.

No rclpy here: the children are the nodes' own entry points, started with this Python, so a
virtual environment and a ROS 2 install behave alike.  Children inherit the environment
whole (the ROS wheels need ``LD_LIBRARY_PATH`` and their bootstrap flag to travel together).
"""

import os
import signal
import subprocess
import sys
import time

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
    """

    def __init__(self, module, parameters=None, extra_args=(), env=None, stdout=None,
                 stderr=None):
        command = [sys.executable, '-m', module]
        command += parameter_arguments(parameters or {}) + list(extra_args)
        self.name = module.rsplit('.', 1)[-1]
        self.process = subprocess.Popen(command, env=env or ros_environment(), stdout=stdout,
                                        stderr=stderr, stdin=subprocess.DEVNULL)

    def poll(self):
        return self.process.poll()

    def interrupt(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)

    def wait(self, timeout=None):
        return self.process.wait(timeout)

    def stop(self, timeout=10.0):
        """SIGINT, then SIGKILL after ``timeout``; returns the exit status."""
        self.interrupt()
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()


def stop_all(nodes, timeout=10.0):
    """Interrupt every node, then wait for each; returns ``{name: exit status}``."""
    for node in nodes:
        node.interrupt()
    return {node.name: node.stop(timeout) for node in nodes}


def wait_for_first_exit(nodes, poll_interval=0.1, deadline=None):
    """Block until one of ``nodes`` exits (or ``deadline`` on the monotonic clock passes)."""
    while True:
        for node in nodes:
            if node.poll() is not None:
                return node
        if deadline is not None and time.monotonic() > deadline:
            return None
        time.sleep(poll_interval)
