"""The metrics against signals whose answers are known."""

import numpy as np
import pytest

from multileg_ros.core import analysis

pytestmark = pytest.mark.quick


def test_growth_rate_of_a_growing_oscillation():
    time = np.arange(0.0, 200.0, 0.05)
    rate = 0.12
    envelope = 1e-10 * np.exp(rate * time)
    phi = np.stack([envelope * np.cos(1.3 * time + k) for k in range(9)], axis=1)
    phi = np.clip(phi, -0.3, 0.3)
    fitted = analysis.growth_rate(time, phi)
    assert fitted == pytest.approx(rate, rel=0.02)


def test_growth_rate_none_without_growth():
    time = np.linspace(0.0, 10.0, 100)
    assert analysis.growth_rate(time, np.zeros((100, 3))) is None


def test_onset_and_late_window():
    time = np.linspace(0.0, 100.0, 1001)
    phi = np.zeros((1001, 9))
    phi[time > 42.0, 4] = 0.2
    metrics = analysis.run_metrics(time, phi, np.full(1001, 2.0), np.full(1001, 3.0))
    assert metrics['onset_time'] == pytest.approx(42.1)
    assert metrics['late_amplitude'] == {'phi1': 0.0, 'phi5': 0.2, 'phi9': 0.0}
    assert metrics['late_head_speed'] == 2.0
    assert metrics['mean_power'] == 3.0
    assert analysis.onset_time(time, phi, threshold=0.5) is None


def test_reported_joints():
    assert analysis.reported_joints(10) == [1, 5, 9]
    assert analysis.reported_joints(2) == [1]
    assert analysis.reported_joints(5) == [1, 2, 4]
