"""Every node exits 0 on SIGINT and SIGTERM whatever callback is running, logging nothing above
INFO; the recorder's bag stays whole.  Many rounds, signals at random moments of busy runs.

Two warnings are the middleware's, not the node's, and are allowed: the line of a process that
the teardown deadline ended while Fast DDS was still deleting its participant (see
``multileg_ros.ros.teardown``; the process still exits 0 in time), and sim_node's line for a
message that Fast DDS refused to publish, now and then, once a reader's process had stopped
(the message is lost, the run goes on).

Each round first waits for what it assumes (states arriving, a first message recorded); only
then does its random delay start.
"""

import random
import re
import signal
import subprocess
import time

import pytest

from multileg_ros.ros.node_main import PUBLISH_REFUSED, TEARDOWN_CUT_SHORT
from helpers import (bag_counts, kill_showing_stacks, Output, recorder_counts,
                     start_console_script, start_recorder)

pytestmark = pytest.mark.nodes

ROUNDS = 6
ABOVE_INFO = re.compile(r'\[(WARN|ERROR|FATAL)\]|Traceback|terminate called|Aborted|'
                        r'KeyboardInterrupt|error_already_set')
SIGNALS = (signal.SIGINT, signal.SIGTERM)
STATE_TOPICS = ('/joint_states', '/head_pose', '/head_twist')


def above_info(text):
    """The lines logged above INFO, but for the middleware's two."""
    return [line for line in text.splitlines() if ABOVE_INFO.search(line)
            and TEARDOWN_CUT_SHORT not in line and PUBLISH_REFUSED not in line]


def interrupt_and_check(processes, signal_number, outputs):
    for process in processes:
        process.send_signal(signal_number)
    for process, output in zip(processes, outputs):
        try:
            status = process.wait(15.0)
        except subprocess.TimeoutExpired:
            pytest.fail(f'no exit within 15 s of {signal_number!r}:\n'
                        + kill_showing_stacks(process, output))
        text = output.text()
        assert status == 0, f'exit {status} on {signal.Signals(signal_number).name}:\n{text}'
        bad = above_info(text)
        assert not bad, f'on {signal.Signals(signal_number).name}: {bad}'


def rounds():
    rng = random.Random(4)
    return [(SIGNALS[k % 2], rng.uniform(0.05, 1.0)) for k in range(ROUNDS)]


FAST_SIM = {'integration_step': 0.001, 'publish_rate': 1000.0}


def wait_for_states(participant, count=2, timeout=60.0):
    """Block until ``count`` joint_states published after this call have arrived."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    arrived = []
    subscription = participant.node.create_subscription(
        JointState, 'joint_states', arrived.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    participant.spin_until(lambda: len(arrived) >= count, timeout, f'{count} joint_states')
    participant.node.destroy_subscription(subscription)


@pytest.mark.parametrize('signal_number, delay', rounds())
def test_sim_node_publishing_at_1khz(participant, domain_id, signal_number, delay):
    sim = start_console_script('sim_node', FAST_SIM, domain_id)
    output = Output(sim)
    wait_for_states(participant)
    time.sleep(delay)
    interrupt_and_check([sim], signal_number, [output])


@pytest.mark.parametrize('signal_number, delay', rounds())
def test_lock_step_in_two_processes_and_in_one(participant, domain_id, signal_number, delay):
    sim = start_console_script('sim_node', {'lock_step': True}, domain_id)
    gait = start_console_script('gait_node', {'lock_step': True, 'gait': 'direct'}, domain_id)
    outputs = [Output(sim), Output(gait)]
    wait_for_states(participant, count=20)
    time.sleep(delay)
    interrupt_and_check([sim, gait], signal_number, outputs)


@pytest.mark.parametrize('signal_number, delay', rounds())
def test_walk_in_lock_step(participant, domain_id, tmp_path, signal_number, delay):
    params = tmp_path / 'walk.yaml'
    params.write_text('sim_node:\n  ros__parameters:\n    lock_step: true\n'
                      'gait_node:\n  ros__parameters:\n    lock_step: true\n')
    walk = start_console_script('walk', {}, domain_id, ['--params-file', str(params)])
    output = Output(walk)
    wait_for_states(participant, count=20)
    time.sleep(delay)
    interrupt_and_check([walk], signal_number, [output])


@pytest.mark.parametrize('signal_number, delay', rounds())
def test_recorder_keeps_a_whole_bag(domain_id, tmp_path, signal_number, delay):
    """Interrupted once it has recorded a first state, the recorder's bag holds every message
    its closing line counts, each state whole; how many there are depends on the machine."""
    from multileg_ros.ros.bags import read_run
    sim = start_console_script('sim_node', FAST_SIM, domain_id)
    recorder = start_recorder(tmp_path / 'bag', domain_id)
    outputs = [Output(recorder), Output(sim)]
    for topic in STATE_TOPICS:
        outputs[0].wait_for(f'first message recorded on {topic}')
    time.sleep(delay)
    interrupt_and_check([recorder], signal_number, outputs[:1])
    interrupt_and_check([sim], signal.SIGINT, outputs[1:])
    written = recorder_counts(outputs[0].text())
    assert bag_counts(tmp_path / 'bag') == written
    assert all(written[topic] >= 1 for topic in STATE_TOPICS)
    run = read_run(tmp_path / 'bag')
    assert len(run.time) >= 1 and run.q.shape[1] == 12


@pytest.mark.parametrize('signal_number, delay', rounds()[:4])
def test_sim_node_with_service_calls_in_flight(participant, domain_id, signal_number, delay):
    from std_srvs.srv import SetBool
    sim = start_console_script('sim_node', FAST_SIM, domain_id)
    output = Output(sim)
    client = participant.node.create_client(SetBool, '/sim_node/pause')
    participant.spin_until(client.service_is_ready, 30.0, 'the pause service')
    deadline = time.monotonic() + delay + 0.3
    answered = 0
    while time.monotonic() < deadline:
        future = client.call_async(SetBool.Request(data=False))
        participant.spin_until(future.done, 5.0, 'an answer of ~/pause')
        answered += 1
    for _ in range(20):
        client.call_async(SetBool.Request(data=False))
    participant.spin_for(0.01)
    interrupt_and_check([sim], signal_number, [output])
    assert answered > 0


@pytest.mark.parametrize('script', ['sim_node', 'bag_recorder'])
@pytest.mark.parametrize('pause', [0.0, 0.05])
def test_a_second_signal_during_shutdown_keeps_the_clean_exit(domain_id, tmp_path, script,
                                                              pause):
    """``multileg run`` and supervisors may signal twice (SIGINT, then SIGTERM): the second
    must not turn the clean exit into death by KeyboardInterrupt (exit -2)."""
    sim = start_console_script('sim_node', FAST_SIM, domain_id)
    recorder = start_console_script('bag_recorder', {'output': str(tmp_path / 'bag')},
                                    domain_id)
    outputs = [Output(sim), Output(recorder)]
    outputs[1].wait_for('first message recorded on /joint_states')
    target, other = (0, 1) if script == 'sim_node' else (1, 0)
    process = (sim, recorder)[target]
    process.send_signal(signal.SIGINT)
    time.sleep(pause)
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
    status = process.wait(15.0)
    text = outputs[target].text()
    assert status == 0, f'exit {status}:\n{text}'
    assert not above_info(text), text
    interrupt_and_check([(sim, recorder)[other]], signal.SIGINT, [outputs[other]])
