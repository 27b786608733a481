"""The run schedule without ROS: its instants against a step-by-step reading of the rules, one
compiled call per stretch between instants, pacing on a wall clock the test moves."""

import math

import numpy as np
import pytest

from multileg_ros.core.model import ChainParameters
from multileg_ros.core.stepped_body import ChainSimulator, validate_forces
from multileg_ros.core.run_schedule import (Event, LOCK_STEP_RETRY_WALL, RunSchedule, steps_per,
                                            timeout_steps)

pytestmark = pytest.mark.quick


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def simulator(step=0.01, n_links=6):
    return ChainSimulator(ChainParameters(n_links=n_links), step, perturbation=0.01, seed=3)


def reference_run(sim, n_steps, publish_every, marker_every, duration_steps, timeout_s,
                  forces):
    """The rules read one step at a time: before each step the timeout, after it the
    publish, marker and end instants.  Returns ``{step_index: events}`` and the states at
    the publish instants."""
    events, states = {}, {}
    sim.hold_forces(validate_forces(forces, sim.params.n_links))
    last_command = 0
    timed_out = False
    for _ in range(n_steps):
        if not timed_out and (sim.step_index - last_command) * sim.step_size > timeout_s:
            sim.zero_forces()
            timed_out = True
            events.setdefault(sim.step_index, set()).add('timeout')
        sim.advance(1)
        index = sim.step_index
        end = index >= duration_steps
        if index % publish_every == 0 or end:
            events.setdefault(index, set()).add('state')
            states[index] = sim.state.copy()
            if index % marker_every == 0:
                events[index].add('markers')
        if end:
            events[index].add('end')
            break
    return events, states


NAMES = {Event.FORCES_TIMED_OUT: 'timeout', Event.STATE: 'state', Event.MARKERS: 'markers',
         Event.END: 'end'}


def test_instants_and_states_equal_a_step_by_step_reading_of_the_rules():
    step, publish_every, marker_every = 0.01, 4, 6
    duration_steps, timeout_s = 97, 0.5
    forces = np.linspace(0.5, 1.5, 6)
    expected_events, expected_states = reference_run(
        simulator(step), 200, publish_every, marker_every, duration_steps, timeout_s, forces)
    sim = simulator(step)
    schedule = RunSchedule(sim, 1.0 / (publish_every * step), 1.0 / (marker_every * step),
                           duration_steps * step, timeout_s)
    schedule.start()
    schedule.take_command(forces)
    events, states = {}, {}
    for due in schedule.steps(200):
        names = {name for event, name in NAMES.items() if event in due}
        if names:
            events.setdefault(due.step_index, set()).update(names)
        if Event.STATE in due:
            states[due.step_index] = sim.state.copy()
    assert events == expected_events
    assert 'timeout' in events[51]  # 0.51 s after the command, the first wait over 0.5 s
    assert 'markers' in events[12] and 'markers' not in events[8]
    assert sorted(states) == sorted(expected_states)
    for index, state in expected_states.items():
        np.testing.assert_array_equal(states[index], state)
    assert schedule.finished and sim.step_index == duration_steps


def test_the_body_is_stepped_in_one_compiled_call_per_stretch_between_instants():
    sim = simulator(0.001)
    calls = []
    advance = sim.advance
    sim.advance = lambda n: calls.append(n) or advance(n)
    schedule = RunSchedule(sim, 100.0)
    schedule.start()
    publishes = sum(Event.STATE in due for due in schedule.steps(1000))
    assert publishes == 100 and calls == [10] * 100


def test_progress_comes_in_tenths_and_the_run_finishes_at_its_duration():
    sim = simulator(0.01)
    schedule = RunSchedule(sim, 10.0, duration=2.005)
    schedule.start()
    dues = list(schedule.steps(10_000))
    progress = [due.step_index for due in dues if Event.PROGRESS in due]
    assert progress == [math.ceil(k * 201 / 10) for k in range(1, 11)]
    assert Event.END in dues[-1] and Event.FINISHED in dues[-1] and Event.STATE in dues[-1]
    assert dues[-1].step_index == 201 and schedule.finished
    assert list(schedule.steps(10)) == [] and sim.step_index == 201


def test_lock_step_asks_once_per_command_and_waits_for_the_final_one():
    clock = FakeClock()
    sim = simulator(0.01)
    schedule = RunSchedule(sim, 100.0, duration=0.05, lock_step=True, steps_per_command=2,
                           clock=clock)
    schedule.start()
    assert schedule.ask_for_command() and not schedule.ask_for_command()
    asked = []
    for _ in range(3):
        assert schedule.take_command(np.ones(6)) == Event.NONE
        asked += [due.step_index for due in schedule.command_steps()
                  if Event.COMMAND_DUE in due]
    assert asked == [2, 4, 5]  # the last command is cut short by the duration
    assert schedule.final_command_pending and not schedule.finished
    assert list(schedule.command_steps()) == [] and sim.step_index == 5
    assert schedule.take_command(np.ones(6)) == Event.FINISHED and schedule.finished


def test_lock_step_asks_again_after_a_second_of_silence():
    clock = FakeClock()
    schedule = RunSchedule(simulator(), 100.0, lock_step=True, clock=clock)
    schedule.start()
    clock.now += LOCK_STEP_RETRY_WALL
    assert schedule.retry() == Event.NONE
    clock.now += 0.01
    assert schedule.retry() == Event.COMMAND_DUE and schedule.asked_again == 1


def paced_run(real_time_factor):
    """A started real-time run of 1 ms steps on a fake wall clock: the clock, the body and
    the schedule."""
    clock = FakeClock()
    sim = simulator(0.001)
    schedule = RunSchedule(sim, 100.0, real_time_factor=real_time_factor, clock=clock)
    schedule.start()
    return clock, sim, schedule


def test_pacing_follows_the_wall_clock_and_skips_ahead_beyond_a_second_behind():
    clock, sim, schedule = paced_run(2.0)
    clock.now += 0.05
    assert sum(Event.STATE in due for due in schedule.paced()) == 10
    assert sim.step_index == 100
    clock.now += 5.0
    dues = list(schedule.paced())
    assert Event.FELL_BEHIND in dues[0] and dues[0].steps_behind == 10_100 - 100
    assert sim.step_index == 100 + 2000  # one wall second of catch-up at factor 2
    schedule.pause(True)
    clock.now += 1.0
    assert list(schedule.paced()) == [] and sim.step_index == 2100


def test_a_resume_keeps_a_running_run_on_the_wall_clock_and_a_paused_one_goes_on_from_now():
    clock, sim, schedule = paced_run(1.0)
    clock.now += 0.0105
    list(schedule.paced())
    assert sim.step_index == 10
    schedule.pause(False)  # running already: the half step the wall clock has begun stays due
    clock.now += 0.0005
    list(schedule.paced())
    assert sim.step_index == 11
    schedule.pause(True)
    clock.now += 1.0
    schedule.pause(False)
    clock.now += 0.002
    list(schedule.paced())
    assert sim.step_index == 13


def test_a_non_finite_state_stops_the_run_until_reset():
    sim = simulator(0.01)
    schedule = RunSchedule(sim, 10.0)
    schedule.start()
    sim.forces = np.full(6, 1e308)
    dues = list(schedule.steps(500))
    assert Event.FAILED in dues[-1] and sim.failed and np.all(np.isfinite(sim.state))
    assert list(schedule.steps(10)) == []
    schedule.reset()
    assert not sim.failed and sim.step_index == 0 and not sim.forces.any()
    assert len(list(schedule.steps(10))) == 1


@pytest.mark.parametrize('rate, step, expected', [(100.0, 0.001, 10), (30.0, 0.01, None),
                                                  (1000.0, 0.001, 1), (2000.0, 0.001, None)])
def test_steps_per_period(rate, step, expected):
    assert steps_per(rate, step) == expected


def test_a_rate_that_does_not_divide_the_step_rate_is_refused_by_name():
    with pytest.raises(ValueError, match='marker_rate 7 Hz does not divide'):
        RunSchedule(simulator(0.01), 10.0, marker_rate=7.0)


@pytest.mark.parametrize('step', [0.01, 0.001, 0.003, 1e-4, 0.25])
def test_the_steps_of_a_timeout_are_the_fewest_that_last_longer_than_it(step):
    """What the schedule adds to a command's step to find its timeout: the fewest steps, at
    least one, whose time is over the timeout, in the floating point of the step-by-step
    rule (whole multiples of the step included)."""
    rng = np.random.default_rng(7)
    for timeout in [0.0, 0.5, 1.0, 0.3, *rng.uniform(0.0, 3.0, 200),
                    *(k * step for k in range(1, 60)), *(k * 0.01 for k in range(1, 60))]:
        steps = timeout_steps(timeout, step)
        assert steps >= 1 and steps * step > timeout, (timeout, steps)
        assert steps == 1 or (steps - 1) * step <= timeout, (timeout, steps)
    assert timeout_steps(math.inf, step) is None


def test_a_timeout_changed_mid_run_moves_the_next_timeout_and_a_command_resumes():
    sim = simulator(0.01)
    schedule = RunSchedule(sim, 100.0, command_timeout=1.0)
    schedule.start()
    assert schedule.take_command(np.ones(6)) == Event.NONE
    assert not any(Event.FORCES_TIMED_OUT in due for due in schedule.steps(10))
    schedule.command_timeout = 0.2  # the command came at step 0: over 0.2 s at step 21
    timed_out = [due.step_index for due in schedule.steps(50)
                 if Event.FORCES_TIMED_OUT in due]
    assert timed_out == [21] and not sim.forces.any()
    assert schedule.take_command(np.ones(6)) == Event.RESUMED
    timed_out = [due.step_index for due in schedule.steps(50)
                 if Event.FORCES_TIMED_OUT in due]
    assert timed_out == [60 + 21] and sim.step_index == 110


def test_the_time_rule():
    """A driven run at real-time factor 0 is lock-step; sim_node alone at 0 runs as fast as
    possible; sim_node owns time in lock-step and at every factor but 1 (or when asked), and
    then the other nodes follow /clock."""
    from multileg_ros.core.time_rule import time_roles
    assert time_roles(0.0) == time_roles(1.0, lock_step=True) == time_roles(
        0.0, lock_step=True) == time_roles(0.0, driven=False, lock_step=True)
    lock_step = time_roles(0.0)
    assert lock_step.lock_step and lock_step.sim_publishes_clock
    assert lock_step.others_follow_clock and not lock_step.driver_follows_clock
    alone = time_roles(0.0, driven=False)
    assert not alone.lock_step and alone.sim_publishes_clock and alone.others_follow_clock
    wall = time_roles(1.0)
    assert not (wall.lock_step or wall.sim_publishes_clock or wall.others_follow_clock)
    assert time_roles(1.0, publish_clock=True).others_follow_clock
    fast = time_roles(5.0)
    assert not fast.lock_step and fast.sim_publishes_clock and fast.others_follow_clock
    assert fast.driver_follows_clock
    asked = time_roles(1.0, use_sim_time=True)
    assert asked.sim_follows_clock and asked.others_follow_clock and asked.driver_follows_clock
    assert not asked.sim_publishes_clock
