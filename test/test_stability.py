"""Critical values, stability maps and continuation against independent routes."""

import functools
import json
import re

import numpy as np
import pytest
from scipy.optimize import brentq


from multileg_ros.core import continuation, critical, floquet, sweep
from multileg_ros.core.critical import critical_value, leading_floquet
from multileg_ros.core.offline import run as run_offline
from multileg_ros.core.study_parameters import canonical, parse_axis, study_point
from helpers import multileg


def paper_critical_value(gait_name, name, **fixed):
    """``critical_value(gait_name, name, fixed=fixed)``, computed once for every test here that
    reads it (none changes the result)."""
    return _critical_value(gait_name, canonical(name), tuple(sorted(fixed.items())))


@functools.lru_cache(maxsize=None)
def _critical_value(gait_name, name, fixed):
    return critical_value(gait_name, name, fixed=dict(fixed))


def steady_walk_exponent(values):
    """Largest real part of the linearised steady walk's eigenvalues (numpy reference
    dynamics, symmetries removed): the constant force's exponent by another route."""
    body, gait = study_point('constant', values)
    jacobian, state = floquet.steady_walk_jacobian(body, gait.forces(0.0, body.n_links))
    _, eigenvalues = floquet.split_symmetries(jacobian, state, body)
    return float(np.max(eigenvalues.real))


@pytest.mark.slow
@pytest.mark.parametrize('name, fixed', [('spring_stiffness', {}),
                                         ('drag_across', {}),
                                         ('spring_stiffness', {'offset': 2.5})])
def test_constant_force_critical_value_equals_the_linearised_steady_walk(name, fixed):
    result = paper_critical_value('constant', name, **fixed)
    low, high = result.bracket
    independent = brentq(lambda v: steady_walk_exponent({**fixed, name: v}), low, high,
                         xtol=1e-14, rtol=1e-12)
    assert result.critical_value == pytest.approx(independent, rel=1e-6)
    assert result.type.startswith('Hopf')


@pytest.mark.slow
@pytest.mark.parametrize('gait_name', ['constant', 'direct', 'retrograde'])
def test_at_the_critical_value_the_multiplier_is_on_the_unit_circle(gait_name):
    result = paper_critical_value(gait_name, 'k')
    assert abs(result.multiplier_abs - 1.0) < 1e-6
    below, above = (leading_floquet([{'spring_stiffness': result.critical_value * f}],
                                    gait_name)[0][0] for f in (1 - 1e-4, 1 + 1e-4))
    assert below > 0.0 > above
    assert result.mode.direction in ('head-to-tail', 'tail-to-head')
    assert len(result.mode.amplitude) == 9 and max(result.mode.amplitude) == 1.0


@pytest.mark.slow
def test_observed_mode_of_the_constant_force_is_the_jacobians_eigenvector():
    result = paper_critical_value('constant', 'k')
    body, gait = study_point('constant', {'spring_stiffness': result.critical_value})
    jacobian, state = floquet.steady_walk_jacobian(body, gait.forces(0.0, 10))
    eigenvalue, vector = floquet.leading_mode(jacobian, state, body, np.real)
    theta = vector[2:12]
    expected = critical.joint_mode(theta[:-1] - theta[1:], standing=False)
    assert result.mode.direction == expected.direction
    assert result.mode.wavelength_links == pytest.approx(expected.wavelength_links, rel=0.02)
    np.testing.assert_allclose(result.mode.amplitude, expected.amplitude, atol=0.02)
    assert result.frequency == pytest.approx(eigenvalue.imag / (2 * np.pi), rel=0.05)


@pytest.mark.slow
def test_the_paper_gaits_need_stiffer_bodies_in_the_order_of_their_oscillation():
    """Direct > constant > retrograde, as the paper's oscillation order says."""
    values = {g: paper_critical_value(g, 'k').critical_value
              for g in ('constant', 'direct', 'retrograde')}
    assert values['direct'] > values['constant'] > values['retrograde'] > 1.0


@pytest.fixture(scope='module')
def constant_branch():
    return continuation.continuation('constant', parse_axis('k=0.8:1.3:11'))


@pytest.mark.slow
def test_continuation_agrees_with_plain_long_runs(constant_branch):
    for index in (0, 3, 5):
        k = constant_branch.values[index]
        body, gait = study_point('constant', {'spring_stiffness': k})
        run = run_offline(body, gait, 1500.0, method='rk4', perturbation=1e-3, output_interval=0.1)
        late = run.time >= 1200.0
        plain = float(np.max(np.abs(run.joint_angles[late])))
        assert constant_branch.amplitude_up[index] == pytest.approx(plain, rel=0.01), k
        assert constant_branch.amplitude_down[index] == pytest.approx(plain, rel=0.01), k


@pytest.mark.slow
def test_branch_starts_where_the_critical_value_says(constant_branch):
    assert constant_branch.verdict.startswith('supercritical')
    critical = paper_critical_value('constant', 'k').critical_value
    assert constant_branch.critical_value == pytest.approx(critical, rel=1e-6)
    assert constant_branch.onset_from_branch == pytest.approx(critical, rel=0.01)
    assert 0.4 < constant_branch.fitted_exponent < 0.65
    stable = np.array(constant_branch.values) > critical * 1.05
    assert np.all(np.array(constant_branch.amplitude_up)[stable] < 1e-3)


@pytest.mark.slow
def test_boundary_points_are_roots_and_match_critical_values(tmp_path):
    spec = sweep.SweepSpec([parse_axis('period=4,8'), parse_axis('k=0.8:2:4')], 'direct',
                           exponent_only=True, floquet_steps=600)
    rows = sweep.run_sweep(spec, tmp_path, table='map.csv')
    boundary = critical.trace_boundary('direct', 'period', 'spring_stiffness', rows,
                                        steps=600)
    assert [x for x, _ in boundary] == [4.0, 8.0]
    for x, y in boundary:
        exponent = leading_floquet([{'period': x, 'spring_stiffness': y}], 'direct')[0][0]
        assert abs(exponent) < 1e-6
        single = critical_value('direct', 'k', fixed={'period': x}).critical_value
        assert y == pytest.approx(single, rel=1e-5)


@pytest.mark.quick
def test_study_parameters_include_offset_and_drag_along():
    for text, name in (('offset=1,2', 'offset'), ('c_x=0.4,0.6', 'drag_along')):
        assert parse_axis(text)[0] == name
    rows = sweep.run_batch(sweep.SweepSpec([parse_axis('offset=0.8,1.6'),
                                            parse_axis('c_x=0.4,0.6')], 'direct',
                                           exponent_only=True).as_dict(),
                           [(0, {'offset': 1.6, 'drag_along': 0.4})])
    body, gait = study_point('direct', {'offset': 1.6, 'drag_along': 0.4})
    expected = floquet.floquet_analysis(body, gait, 200, check_convergence=False)
    assert rows[0]['leading_exponent'] == pytest.approx(expected.leading_exponent, abs=1e-9)


@pytest.mark.slow
def test_critical_command_writes_its_json(tmp_path):
    result = multileg('critical', '--gait', 'retrograde', '--param', 'k', '--json',
                      tmp_path / 'critical.json')
    assert result.returncode == 0, result.stderr
    data = json.loads((tmp_path / 'critical.json').read_text())
    assert {'critical_value', 'type', 'multiplier_angle', 'mode'} <= set(data)
    assert data['critical_value'] == pytest.approx(paper_critical_value('retrograde', 'k')
                                                   .critical_value, rel=1e-9)
    assert 'Neimark-Sacker' in data['type'] and 'wavelength' in result.stdout


@pytest.mark.slow
def test_map_and_branch_commands_write_their_files(tmp_path):
    result = multileg('stability-map', '--gait', 'direct', '--x', 'period=4:8:3', '--y',
                      'k=0.8:2:3', '--out', tmp_path / 'map')
    assert result.returncode == 0, result.stderr
    for name in ('map.csv', 'boundary.csv', 'map.png'):
        assert (tmp_path / 'map' / name).stat().st_size > 40
    assert len((tmp_path / 'map' / 'boundary.csv').read_text().splitlines()) == 4
    again = multileg('stability-map', '--gait', 'direct', '--x', 'period=4:8:3', '--y',
                     'k=0.8:2:3', '--out', tmp_path / 'map')
    assert again.returncode == 0 and 'map: 9 / 9 points' in again.stderr.splitlines()[0]
    result = multileg('continuation', '--gait', 'constant', '--param', 'k=1.0:1.3:4',
                      '--t-settle', '120', '--t-measure', '60', '--out', tmp_path / 'branch')
    assert result.returncode == 0, result.stderr
    assert len((tmp_path / 'branch' / 'branch.csv').read_text().splitlines()) == 5
    assert (tmp_path / 'branch' / 'branch.png').stat().st_size > 1000
    summary = json.loads((tmp_path / 'branch' / 'branch.json').read_text())
    assert summary['gait'] == 'constant' and summary['parameter'] == 'spring_stiffness'
    assert f"constant gait along spring_stiffness: {summary['verdict']}" in result.stdout
    assert f"spring_stiffness = {summary['critical_value']:.8g}" in result.stdout
    assert 1.0 < summary['critical_value'] < 1.3
    assert summary['verdict'].startswith(summary['bifurcation'])
    swept = [float(line.split(',')[0]) for line in
             (tmp_path / 'branch' / 'branch.csv').read_text().splitlines()[1:]]
    assert set(summary['unsettled_values']) <= set(swept)
    assert ('not settled' in summary['verdict']) == bool(summary['unsettled_values'])


@pytest.mark.quick
@pytest.mark.parametrize('args, message', [
    (['critical', '--gait', 'direct', '--param', 'speed'], "unknown parameter 'speed'"),
    (['critical', '--gait', 'direct', '--param', 'k', '--set', 'mass=2'], 'mass is read-only'),
    (['critical', '--gait', 'direct', '--param', 'k', '--set', 'legs=2'],
     "unknown parameter 'legs'"),
    (['critical', '--gait', 'direct', '--param', 'k', '--set', 'd=nan'], 'must be finite'),
    (['critical', '--gait', 'direct', '--param', 'k', '--bracket', '2,3'],
     'no crossing of the leading exponent for spring_stiffness in [2, 3]'),
    (['critical', '--gait', 'direct', '--param', 'k', '--bracket', 'a,b'], 'expected LO,HI'),
    (['stability-map', '--gait', 'direct', '--x', 'period=4:8:1', '--y', 'k=1,2', '--out',
      '{out}'], 'COUNT >= 2'),
    (['stability-map', '--gait', 'direct', '--x', 'period=4,8', '--y', 'N=5,10', '--out',
      '{out}'], 'needs a continuous parameter'),
    (['continuation', '--gait', 'direct', '--param', 'k=1', '--out', '{out}'],
     'give at least 2 values'),
    (['continuation', '--gait', 'direct', '--param', 'yaw_inertia=0.1:0.2:3', '--out',
      '{out}'], 'yaw_inertia is read-only'),
])
def test_bad_study_input_gives_one_line_and_no_output(tmp_path, args, message):
    result = multileg(*[a.format(out=tmp_path / 'out') for a in args])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not (tmp_path / 'out').exists()


# The retrograde wave's stable window of phase lags at the paper's body, and a narrower one
# at k = 0.993: the window closes a little below it.  Roots as found with a bracket.
PAPER_WINDOW = (-0.48208579, -0.34461686)
NARROW_K = 0.993


# One spelling in the quick tier, the others with the slow (each runs the root finder).
@pytest.mark.parametrize('bracket', [
    pytest.param(['--bracket', '-0.45,-0.30'], marks=pytest.mark.quick),
    pytest.param(['--bracket=-0.45,-0.30'], marks=pytest.mark.slow),
    pytest.param(['--bracket', '-0.30,-0.45'], marks=pytest.mark.slow)])
def test_a_negative_bracket_is_read_in_every_spelling(bracket):
    result = multileg('critical', '--gait', 'retrograde', '--param', 'phase_lag', *bracket)
    assert result.returncode == 0, result.stderr
    assert f'phase_lag = {PAPER_WINDOW[1]:.8g}' in result.stdout


@pytest.mark.slow
def test_option_values_may_start_with_a_minus_sign_in_every_command(tmp_path):
    result = multileg('sweep', '--axis', 'phase_lag=-0.7,-0.6', '--t-end', '6', '--out',
                      tmp_path / 'sweep', '--set', 'offset=1.1', '--gait', 'retrograde')
    assert result.returncode == 0, result.stderr
    result = multileg('simulate', '--gait', 'direct', '--offset', '-0.5', '--t-end', '1',
                      '--out', tmp_path / 'sim')
    assert result.returncode == 0, result.stderr


@pytest.mark.quick
def test_the_scan_grid_finds_every_window_as_wide_as_its_stated_resolution():
    """Both ends of any window of the stated width are bracketed, wherever it lies."""
    rng = np.random.default_rng(3)
    for name, start, width_of in (('phase_lag', 0.0, lambda low, high: 0.02),
                                  ('spring_stiffness', 1.0,
                                   lambda low, high: 0.02 * (high - low))):
        scan = critical.default_scan(name, start)
        low, high = scan.values[0], scan.values[-1]
        width = width_of(low, high)
        for left in rng.uniform(low, high - width, 300):
            window = (left, left + width)
            exponents = [-1.0 if window[0] < v < window[1] else 1.0 for v in scan.values]
            brackets = critical.sign_changes(scan.values, exponents)
            assert len(brackets) == 2, (name, window)
            assert brackets[0][0] <= window[0] <= brackets[0][1]
            assert brackets[1][0] <= window[1] <= brackets[1][1]


@pytest.mark.slow
def test_critical_without_a_bracket_reports_both_ends_of_a_narrow_stable_window():
    """At k = 0.993 the retrograde wave is stable only for lags in a window a third as wide
    as the paper's (the old 25-value scan, 0.26 rad apart, found no crossing at all)."""
    results, scan = critical.critical_values('retrograde', 'phase_lag',
                                              fixed={'spring_stiffness': NARROW_K})
    assert '0.0199 rad apart' in scan.resolution
    assert len(results) == 2
    (low, high) = (result.critical_value for result in results)
    assert 0.02 < high - low < 0.5 * (PAPER_WINDOW[1] - PAPER_WINDOW[0])
    assert [result.stable_above for result in results] == [True, False]
    assert all('Neimark-Sacker' in result.type for result in results)
    # Independently: the exponent at full resolution is negative inside, positive just outside.
    inside, below, above = leading_floquet([
        {'spring_stiffness': NARROW_K, 'phase_lag': v}
        for v in (0.5 * (low + high), low - 0.005, high + 0.005)], 'retrograde')
    assert inside[0] < 0.0 < below[0] and above[0] > 0.0
    for result in results:
        with_bracket = critical_value('retrograde', 'phase_lag', result.bracket,
                                      {'spring_stiffness': NARROW_K})
        assert with_bracket.critical_value == pytest.approx(result.critical_value, abs=1e-9)


@pytest.mark.slow
def test_at_a_slightly_softer_body_the_retrograde_scan_finds_no_stable_lag():
    """At k = 0.990 the retrograde wave's window is gone (docs/stability.md): the scan over
    every lag finds no crossing, and says the walk is unstable throughout."""
    result = multileg('critical', '--gait', 'retrograde', '--param', 'phase_lag', '--set',
                      'k=0.990')
    assert result.returncode == 2
    found = re.search(r'no crossing of the leading exponent for phase_lag in the scan of .*: '
                      r'it lies between (\S+) and (\S+), unstable throughout', result.stderr)
    assert found, result.stderr
    lowest, highest = map(float, found.groups())
    assert 0.0 < lowest < highest
    # Independently, at full resolution: in the middle of the window of Table 1's body.
    middle = 0.5 * (PAPER_WINDOW[0] + PAPER_WINDOW[1])
    exponent, _, _ = leading_floquet([{'spring_stiffness': 0.990, 'phase_lag': middle}],
                                     'retrograde')[0]
    assert exponent > 0.0


@pytest.mark.slow
def test_critical_command_without_a_bracket_prints_both_ends_of_the_paper_window():
    result = multileg('critical', '--gait', 'retrograde', '--param', 'phase_lag')
    assert result.returncode == 0, result.stderr
    assert '2 crossing(s)' in result.stdout and '0.0199 rad apart' in result.stdout
    for value, side in zip(PAPER_WINDOW, ('above', 'below')):
        assert f'phase_lag = {value:.8g}: the straight walk is stable {side} it' in result.stdout
