"""sim_node speaks ROS 2's simulator standard: simulation_interfaces over DDS, with a client
of the same types in the test process."""

import math
from pathlib import Path
import re
import sys

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from helpers import Output, start_console_script, start_process, stop
from multileg_ros.ros import conversions

simulation_interfaces = pytest.importorskip(
    'simulation_interfaces', reason='simulation_interfaces is built by multileg interfaces build')
from simulation_interfaces.action import SimulateSteps  # noqa: E402
from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures  # noqa: E402
from simulation_interfaces.srv import (GetEntities, GetEntityState, GetSimulationState,  # noqa
                                       GetSimulatorFeatures, ResetSimulation, SetEntityState,
                                       SetSimulationState, StepSimulation)

pytestmark = pytest.mark.nodes

HERE = Path(__file__).resolve().parent
NODE = '/sim_node'
OK = Result.RESULT_OK
# Deeper than every state of a run: the test takes them only while it spins, and a lock-step
# sim_node runs ahead meanwhile (a reader of depth 1000 had lost the first of 2001 states).
STATE_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


def call(participant, service_type, name, request=None, changes_nothing=False):
    """The answer of sim_node's ``name``; a query (``get_...``) or a request that is to be
    refused (``changes_nothing``) is sent again while its answer is lost."""
    again = changes_nothing or name.startswith('get_')
    return participant.call(service_type, f'{NODE}/{name}',
                            request if request is not None else service_type.Request(),
                            resend_after=2.0 if again else None)


def set_state(participant, state):
    return call(participant, SetSimulationState, 'set_simulation_state',
                SetSimulationState.Request(state=SimulationState(state=state))).result


def simulation_state(participant):
    return call(participant, GetSimulationState, 'get_simulation_state').state.state


def entity_state(participant):
    answer = call(participant, GetEntityState, 'get_entity_state',
                  GetEntityState.Request(entity='body'))
    assert answer.result.result == OK, answer.result.error_message
    return answer.state


def stamp_ns(state):
    return conversions.time_ns_of(state.header.stamp)


def start_sim(domain_id, **parameters):
    """sim_node, stamping in simulated time (it publishes /clock)."""
    sim = start_console_script('sim_node', {'publish_clock': True, **parameters}, domain_id)
    return sim, Output(sim)


def test_features_are_exactly_what_is_served(participant, domain_id):
    sim, output = start_sim(domain_id, real_time_factor=1.0)
    try:
        features = set(call(participant, GetSimulatorFeatures,
                            'get_simulator_features').features.features)
    finally:
        stop(sim, output=output)
    assert features == {
        SimulatorFeatures.ENTITY_STATE_GETTING, SimulatorFeatures.ENTITY_STATE_SETTING,
        SimulatorFeatures.SIMULATION_RESET, SimulatorFeatures.SIMULATION_RESET_TIME,
        SimulatorFeatures.SIMULATION_RESET_STATE, SimulatorFeatures.SIMULATION_STATE_GETTING,
        SimulatorFeatures.SIMULATION_STATE_SETTING, SimulatorFeatures.SIMULATION_STATE_PAUSE,
        SimulatorFeatures.STEP_SIMULATION_SINGLE, SimulatorFeatures.STEP_SIMULATION_MULTIPLE,
        SimulatorFeatures.STEP_SIMULATION_ACTION}


def test_states_follow_the_standards_transitions_and_quitting_ends_the_node(participant,
                                                                           domain_id):
    sim, output = start_sim(domain_id, real_time_factor=1.0)
    try:
        assert simulation_state(participant) == SimulationState.STATE_PLAYING
        assert set_state(participant, SimulationState.STATE_PLAYING).result == \
            SetSimulationState.Response.ALREADY_IN_TARGET_STATE
        assert set_state(participant, SimulationState.STATE_PAUSED).result == OK
        assert simulation_state(participant) == SimulationState.STATE_PAUSED
        held = stamp_ns(entity_state(participant))
        assert set_state(participant, SimulationState.STATE_STOPPED).result == OK
        assert simulation_state(participant) == SimulationState.STATE_STOPPED
        assert held > 0 and stamp_ns(entity_state(participant)) == 0
        assert set_state(participant, SimulationState.STATE_PAUSED).result == \
            SetSimulationState.Response.INCORRECT_TRANSITION
        assert set_state(participant, SimulationState.STATE_NO_WORLD).result == \
            Result.RESULT_FEATURE_UNSUPPORTED
        assert simulation_state(participant) == SimulationState.STATE_STOPPED
        assert set_state(participant, SimulationState.STATE_PLAYING).result == OK
        assert simulation_state(participant) == SimulationState.STATE_PLAYING
        assert set_state(participant, SimulationState.STATE_QUITTING).result == OK
        sim.wait(30)
    finally:
        status, log = stop(sim, output=output)
    assert status == 0, log
    assert 'quitting at t = ' in log
    assert 'published joint_states, head_pose, head_twist' in log


def test_bad_requests_fail_with_their_codes_and_change_nothing(participant, domain_id):
    sim, output = start_sim(domain_id, real_time_factor=1.0)
    try:
        step = call(participant, StepSimulation, 'step_simulation',
                    StepSimulation.Request(steps=3), changes_nothing=True).result
        assert step.result == Result.RESULT_OPERATION_FAILED and 'paused' in step.error_message
        assert simulation_state(participant) == SimulationState.STATE_PLAYING
        assert set_state(participant, SimulationState.STATE_PAUSED).result == OK
        before = entity_state(participant)
        spawned = call(participant, ResetSimulation, 'reset_simulation',
                       ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_SPAWNED),
                       changes_nothing=True)
        assert spawned.result.result == Result.RESULT_FEATURE_UNSUPPORTED
        for service_type, name in ((GetEntityState, 'get_entity_state'),
                                   (SetEntityState, 'set_entity_state')):
            unknown = call(participant, service_type, name,
                           service_type.Request(entity='centipede'), changes_nothing=True)
            assert unknown.result.result == Result.RESULT_NOT_FOUND, name
        moved = SetEntityState.Request(entity='body')
        moved.state.pose.position.x = math.nan
        moved.state.pose.orientation.w = 1.0
        invalid = call(participant, SetEntityState, 'set_entity_state', moved,
                       changes_nothing=True)
        assert invalid.result.result == SetEntityState.Response.INVALID_POSE
        after = entity_state(participant)
        assert simulation_state(participant) == SimulationState.STATE_PAUSED
        assert (stamp_ns(after), after.pose, after.twist) == (stamp_ns(before), before.pose,
                                                             before.twist)
        found = call(participant, GetEntities, 'get_entities')
        assert found.result.result == OK and list(found.entities) == ['body']
    finally:
        stop(sim, output=output)


def test_the_entity_state_is_set_with_the_joints_kept(participant, domain_id):
    from sensor_msgs.msg import JointState
    sim, output = start_sim(domain_id, real_time_factor=1.0, perturbation=0.2)
    joints = []
    participant.node.create_subscription(JointState, 'joint_states', joints.append, STATE_QOS)
    try:
        assert set_state(participant, SimulationState.STATE_PAUSED).result == OK
        paused_at = stamp_ns(entity_state(participant))
        participant.spin_until(lambda: any(conversions.time_ns_of(m.header.stamp) == paused_at
                                           for m in joints), 30.0, 'the paused state')
        moved = SetEntityState.Request(entity='body')
        moved.state.pose.position.x, moved.state.pose.position.y = 3.0, -2.0
        moved.state.pose.orientation.z = math.sin(0.35)
        moved.state.pose.orientation.w = math.cos(0.35)
        moved.state.twist.linear.x, moved.state.twist.angular.z = 0.5, 0.1
        received = len(joints)
        assert call(participant, SetEntityState, 'set_entity_state',
                    moved).result.result == OK
        state = entity_state(participant)
        assert (state.pose.position.x, state.pose.position.y) == (3.0, -2.0)
        assert conversions.yaw_of(state.pose.orientation) == pytest.approx(0.7, abs=1e-12)
        assert (state.twist.linear.x, state.twist.linear.y, state.twist.angular.z) == (
            0.5, 0.0, 0.1)
        participant.spin_until(lambda: len(joints) > received, 30.0, 'the moved state')
        (held,) = [m for m in joints[:received]
                   if conversions.time_ns_of(m.header.stamp) == paused_at]
        placed = joints[received]
        assert conversions.time_ns_of(placed.header.stamp) == paused_at
        # Kept to rounding: the other links turn with the head by the same angle.
        np.testing.assert_allclose(placed.position, held.position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(placed.velocity, held.velocity, rtol=0, atol=1e-12)
        assert max(map(abs, placed.position)) > 0.01
    finally:
        stop(sim, output=output)


def test_a_cancelled_simulate_steps_leaves_it_paused_at_a_whole_step(participant, domain_id):
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    sim, output = start_sim(domain_id, lock_step=True, steps_per_command=5,
                            publish_rate=20.0)
    gait = start_console_script('gait_node', {'lock_step': True, 'gait': 'direct'}, domain_id)
    client = ActionClient(participant.node, SimulateSteps, f'{NODE}/simulate_steps')
    feedback = []
    try:
        participant.spin_until(lambda: output.has('lock-step: 5 step(s)'), 60.0,
                               'sim_node to start')
        assert set_state(participant, SimulationState.STATE_PAUSED).result == OK
        start = stamp_ns(entity_state(participant))
        participant.spin_until(client.server_is_ready, 30.0, 'the action server')
        sent = client.send_goal_async(SimulateSteps.Goal(steps=1000),
                                      feedback_callback=lambda m: feedback.append(m.feedback))
        participant.spin_until(sent.done, 30.0, 'the goal accepted')
        goal = sent.result()
        assert goal.accepted
        participant.spin_until(lambda: feedback, 30.0, 'feedback')
        cancel = goal.cancel_goal_async()
        participant.spin_until(cancel.done, 30.0, 'the cancel answered')
        outcome = goal.get_result_async()
        participant.spin_until(outcome.done, 30.0, 'the result')
        assert outcome.result().status == GoalStatus.STATUS_CANCELED
        message = outcome.result().result.result.error_message
        assert re.fullmatch(r'cancelled after \d+ of 1000 steps', message), message
        done = int(message.split()[2])
        # rclpy's client drops feedback that comes after the result (they travel apart), and
        # a reader of depth 10 may lose some between: what arrived is in order, up to done.
        completed = [f.completed_steps for f in feedback]
        assert 0 < completed[-1] <= done < 1000
        assert completed == sorted(set(completed))
        assert all(f.remaining_steps == 1000 - f.completed_steps for f in feedback)
        assert simulation_state(participant) == SimulationState.STATE_PAUSED
        assert stamp_ns(entity_state(participant)) == start + done * 10_000_000
    finally:
        stop(gait)
        stop(sim, output=output)


def state_bytes(participant, store):
    """Subscribe raw to the three state topics: ``store[0 | 1 | 2]``, the ``(stamp, bytes)``
    of ``joint_states``, ``head_pose`` and ``head_twist`` in arrival order (the stamp read
    from the header, the first field of each)."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from sensor_msgs.msg import JointState
    for index, (topic, message_type) in enumerate((('joint_states', JointState),
                                                   ('head_pose', PoseStamped),
                                                   ('head_twist', TwistStamped))):
        def keep(raw, index=index):
            seconds, nanoseconds = (int.from_bytes(raw[4:8], 'little'),
                                    int.from_bytes(raw[8:12], 'little'))
            store.setdefault(index, []).append((seconds * 10 ** 9 + nanoseconds, bytes(raw)))
        participant.node.create_subscription(message_type, topic, keep, STATE_QOS, raw=True)


def segments(messages):
    """The messages split where their stamps go back (a reset): a list of runs."""
    runs, last = [[]], None
    for stamp, raw in messages:
        if last is not None and stamp < last:
            runs.append([])
        runs[-1].append((stamp, raw))
        last = stamp
    return runs


# The two lock-step drivers: a gait, and a controller with an internal state (the head-speed
# PI's integral), which a reset must start again for the run to repeat.  Each is asked at its
# command instants (steps of 0.01 s), and a controller commands from the state of its
# instant, so sim_node publishes there; the controller reads the states too, so sim_node
# waits for two readers of them (it and this test).
DRIVERS = {
    'gait_node': ({'gait': 'direct'}, 10, 10.0, 1),
    'controller_node': ({'controller': 'multileg_ros.example_controllers.head_speed:HeadSpeedPI',
                         'target_speed': 1.9}, 5, 20.0, 2),
}


@pytest.mark.parametrize('driver', DRIVERS)
def test_after_a_reset_under_a_lock_step_driver_the_run_repeats_byte_for_byte(participant,
                                                                            domain_id, driver):
    values, steps_per_command, publish_rate, readers = DRIVERS[driver]
    store = {}
    state_bytes(participant, store)
    sim, output = start_sim(domain_id, lock_step=True, steps_per_command=steps_per_command,
                            publish_rate=publish_rate, perturbation=1e-3,
                            wait_for_subscribers=readers,
                            wait_for_topics=['joint_states', 'head_pose', 'head_twist'])
    gait = start_console_script(driver, {'lock_step': True, **values}, domain_id)
    try:
        first_ten = round(10 * publish_rate) + 1  # t = 0 ... 10 s
        participant.spin_until(lambda: len(store.get(2, [])) >= first_ten, 60.0, '10 s')
        assert set_state(participant, SimulationState.STATE_PAUSED).result == OK
        reset = call(participant, ResetSimulation, 'reset_simulation',
                     ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_DEFAULT))
        assert reset.result.result == OK
        assert set_state(participant, SimulationState.STATE_PLAYING).result == OK
        participant.spin_until(
            lambda: all(len(segments(store.get(i, []))) > 1
                        and len(segments(store[i])[-1]) >= first_ten for i in range(3)),
            60.0, '10 s after the reset')
    finally:
        stop(gait)
        stop(sim, output=output)
    for index in range(3):
        before, *_, after = segments(store[index])
        assert before[:first_ten] == after[:first_ten], index
        assert before[first_ten - 1][0] == 10 * 10 ** 9


def run_recorded(participant, domain_id, stepped):
    store = {}
    state_bytes(participant, store)
    sim, output = start_sim(domain_id, lock_step=True, steps_per_command=5, publish_rate=20.0,
                            duration=100.0, perturbation=1e-3, wait_for_subscribers=1,
                            wait_for_topics=['joint_states', 'head_pose', 'head_twist'])
    client = None
    if stepped:
        client = start_process([sys.executable, str(HERE / 'stepping_client.py'), NODE,
                                '10000', '777'], domain_id)
        client_output = Output(client)
        participant.spin_until(lambda: client_output.has('paused'), 60.0, 'the pause')
    gait = start_console_script('gait_node', {'lock_step': True, 'gait': 'direct'}, domain_id)
    try:
        participant.spin_until(lambda: sim.poll() is not None, 300.0, 'sim_node to finish')
        participant.spin_until(lambda: all(len(store.get(i, [])) == 2001 for i in range(3)),
                               30.0, 'every state')
        if client is not None:
            assert client.wait(60) == 0, client_output.text()
            assert client_output.text().splitlines()[-1] == 'done'
    finally:
        stop(gait)
        status, log = stop(sim, output=output)
    assert status == 0, log
    return store


def test_a_run_stepped_through_the_standard_equals_one_that_was_not(participant, domain_id):
    """100 s of the direct wave in lock-step (5 steps a command), once played and once
    stepped by a client of simulation_interfaces alone in calls of 777 steps (which end in
    the middle of command periods): the same states, bit for bit."""
    from helpers import fresh_domain_id, Participant
    played = run_recorded(participant, domain_id, stepped=False)
    other = Participant(fresh_domain_id())
    try:
        stepped = run_recorded(other, int(other.context.get_domain_id()), stepped=True)
    finally:
        other.close()
    for index in range(3):
        assert len(played[index]) == 2001
        assert stepped[index] == played[index], index
