"""The teardown deadline: a process whose middleware teardown does not end (Fast DDS's wait in
``DomainParticipant::set_listener``, inside an rclpy call that holds the GIL) exits with its
run's status and one line once the deadline passes; one that ends in time is left alone.

The hang is stood in for by libc's ``sleep`` called with the GIL held (``ctypes.PyDLL``), so
that neither a Python thread nor a Python signal handler could end it.
"""

import signal
import subprocess
import sys
import textwrap

import pytest

from multileg_ros.ros.node_main import TEARDOWN_LIMIT_WALL
from helpers import Output, start_process

HOLD_THE_GIL = 'import ctypes; ctypes.PyDLL(None).sleep(600)'


def run_python(source, timeout=60.0):
    return subprocess.run([sys.executable, '-c', textwrap.dedent(source)], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.quick
def test_a_process_stuck_with_the_gil_held_exits_with_its_status_and_says_why():
    done = run_python(f'''
        from multileg_ros.ros.teardown import arm_exit_deadline
        print('output before the deadline', flush=False)
        assert arm_exit_deadline(0.5, 3, '[WARN] [probe]: deadline reached')
        {HOLD_THE_GIL}
        ''')
    assert done.returncode == 3, done.stderr
    assert done.stdout.splitlines() == ['output before the deadline',
                                        '[WARN] [probe]: deadline reached']


@pytest.mark.quick
def test_a_process_that_ends_in_time_keeps_its_own_status_and_prints_nothing():
    done = run_python('''
        import sys
        from multileg_ros.ros.teardown import arm_exit_deadline
        assert arm_exit_deadline(30.0, 0, 'deadline reached')
        sys.exit(5)
        ''')
    assert done.returncode == 5 and 'deadline' not in done.stdout + done.stderr


@pytest.mark.nodes
def test_a_node_whose_teardown_hangs_finishes_its_outputs_then_exits_0(tmp_path, domain_id):
    """SIGINT to a node whose destroy_node never returns: ``finish()`` has written its
    output, and the process exits 0 with the line, within the deadline."""
    marker = tmp_path / 'finished'
    script = tmp_path / 'stuck_node.py'
    script.write_text(textwrap.dedent(f'''
        from rclpy.node import Node
        from multileg_ros.ros.node_main import run_node

        class StuckNode(Node):
            def __init__(self):
                super().__init__('stuck_node')
                self.get_logger().info('spinning')

            def finish(self):
                open({str(marker)!r}, 'w').write('closed')

            def destroy_node(self):
                {HOLD_THE_GIL}

        raise SystemExit(run_node(StuckNode))
        '''))
    process = start_process([sys.executable, str(script)], domain_id)
    output = Output(process)
    output.wait_for('spinning')
    process.send_signal(signal.SIGINT)
    status = process.wait(60.0)
    output = output.text()
    assert status == 0, output
    assert marker.read_text() == 'closed'
    assert (f'had not finished deleting the DDS participant {TEARDOWN_LIMIT_WALL:g} s after the '
            'run ended') in output
    assert 'exiting with status 0' in output
