"""The wave's period in simulated time is the gait's at every real-time factor.

sim_node and gait_node are started as ``multileg run`` starts them (``cli.run.sim_and_gait``),
with a recorder that sim_node waits for; the period is measured from the recorded
applied_forces, on the simulator's stamps.
"""

import subprocess

import numpy as np
import pytest

from multileg_ros.cli import processes
from multileg_ros.cli.run import sim_and_gait
from multileg_ros.core.gaits import PAPER_OFFSET, PAPER_PERIOD
from multileg_ros.ros.bags import read_run

pytestmark = pytest.mark.slow


def upward_crossings(time, values, level):
    """Times at which ``values`` crosses ``level`` upwards, linearly interpolated."""
    above = values > level
    rising = np.flatnonzero(~above[:-1] & above[1:])
    fraction = (level - values[rising]) / (values[rising + 1] - values[rising])
    return time[rising] + fraction * (time[rising + 1] - time[rising])


@pytest.mark.parametrize('real_time_factor, duration', [(1.0, 14.0), (5.0, 40.0)])
def test_the_wave_period_in_simulated_time_is_the_gaits(tmp_path, domain_id,
                                                        real_time_factor, duration):
    env = processes.ros_environment(domain_id)
    follows_sim_time = real_time_factor != 1.0
    recorder_log = open(tmp_path / 'recorder.log', 'w')
    recorder = processes.NodeProcess(
        'multileg_ros.ros.bag_recorder',
        {'output': str(tmp_path / 'bag'), 'use_sim_time': follows_sim_time}, env=env,
        stdout=recorder_log, stderr=subprocess.STDOUT)
    nodes = sim_and_gait('direct', duration, real_time_factor, False, 10, 1e-9,
                         extra_sim_parameters={'wait_for_subscribers': 1}, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        status = nodes[0].wait(timeout=duration / real_time_factor + 120.0)
        log = nodes[0].process.stdout.read().decode()
    finally:
        statuses = processes.stop_all(nodes[1:] + [recorder])
        recorder_log.close()
    recorded = (tmp_path / 'recorder.log').read_text()
    assert status == 0 and set(statuses.values()) == {0}, (statuses, log, recorded)
    run = read_run(tmp_path / 'bag')
    head_force = run.forces[:, 0]
    driven = np.flatnonzero(head_force != 0.0)
    crossings = upward_crossings(run.time[driven], head_force[driven], PAPER_OFFSET)
    assert len(crossings) >= 2, crossings
    periods = np.diff(crossings)
    assert np.mean(periods) == pytest.approx(PAPER_PERIOD, rel=0.01), periods
