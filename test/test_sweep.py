"""Parameter sweeps: batched runs, resumption, Dask, refusals."""

import csv
import json

import numpy as np
import pytest

from multileg_ros.core import sweep
from multileg_ros.core.engines import LocalEngine
from multileg_ros.core.analysis import largest_late_amplitude
from multileg_ros.core.floquet import floquet_analysis
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.dask_engine import DaskEngine
from helpers import multileg


SMALL = dict(t_end=30.0, output_interval=0.1, perturbation=1e-3)


def read_csv(path):
    with open(path) as stream:
        return list(csv.DictReader(stream))


@pytest.mark.quick
def test_batched_run_equals_one_by_one():
    params = ChainParameters(n_links=6)
    gait_list = [make_gait('direct', phase_lag=lag) for lag in (0.2, 0.5, 1.0)]
    batch = run_offline(params, gait_list, 20.0, method='rk4', perturbation=1e-3,
                        seed=[4, 5, 6])
    for b, gait in enumerate(gait_list):
        single = run_offline(params, gait, 20.0, method='rk4', perturbation=1e-3, seed=4 + b)
        np.testing.assert_array_equal(batch[b].joint_angles, single.joint_angles)
        np.testing.assert_array_equal(batch[b].forcing_power, single.forcing_power)


@pytest.mark.quick
def test_sweep_rows_agree_with_single_runs(tmp_path):
    spec = sweep.SweepSpec([sweep.parse_axis('phase_lag=-0.6283185307179586,0.6283185307179586'),
                            sweep.parse_axis('k=1,2')], **SMALL)
    rows = sweep.run_sweep(spec, tmp_path)
    assert [r['index'] for r in rows] == [0, 1, 2, 3]
    row = next(r for r in rows if r['phase_lag'] > 0 and r['spring_stiffness'] == 1.0)
    single = run_offline(ChainParameters(), make_gait('direct'), 30.0, method='rk4',
                         output_interval=0.1, perturbation=1e-3)
    from multileg_ros.core.analysis import result_metrics
    expected = result_metrics(single)
    assert row['late_amplitude'] == pytest.approx(largest_late_amplitude(expected), abs=1e-12)
    assert row['late_head_speed'] == pytest.approx(expected['late_head_speed'], abs=1e-12)
    exponent = floquet_analysis(ChainParameters(), make_gait('direct'),
                                check_convergence=False).leading_exponent
    assert row['leading_exponent'] == pytest.approx(exponent, abs=1e-5)
    weight = 10 * 1.0
    assert row['cost_of_transport'] == pytest.approx(
        expected['mean_power'] / (weight * expected['late_head_speed']))
    table = read_csv(tmp_path / 'sweep.csv')
    assert len(table) == 4 and set(sweep.COLUMNS) <= set(table[0])


@pytest.mark.quick
def test_interrupted_sweep_resumes_without_redoing_points(tmp_path):
    spec = sweep.SweepSpec([sweep.parse_axis('amplitude=0.5:1.5:4')], **SMALL)
    full = sweep.run_sweep(spec, tmp_path / 'full', max_batch=1)
    partial_dir = tmp_path / 'partial'
    first_batch = spec.batches(max_batch=2)[0]
    partial_dir.mkdir()
    (partial_dir / 'sweep.json').write_text(json.dumps(spec.as_dict()))
    with open(partial_dir / 'points.jsonl', 'w') as sink:
        for row in sweep.run_batch(spec.as_dict(), first_batch):
            sink.write(json.dumps(row) + '\n')
        sink.write('{"index": 3, "torn')
    computed = []
    original = sweep.run_batch

    def counting(spec_dict, members, workers=None):
        computed.extend(index for index, _ in members)
        return original(spec_dict, members, workers)

    sweep.run_batch = counting
    try:
        resumed = sweep.run_sweep(spec, partial_dir)
    finally:
        sweep.run_batch = original
    assert sorted(computed) == [2, 3]
    assert [r['index'] for r in resumed] == [0, 1, 2, 3]
    for a, b in zip(full, resumed):
        assert a == pytest.approx(b)
    other = sweep.SweepSpec([sweep.parse_axis('amplitude=0.5:1.5:5')], **SMALL)
    with pytest.raises(ValueError, match='holds a different sweep'):
        sweep.run_sweep(other, partial_dir)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(tmp_path):
    spec = sweep.SweepSpec([sweep.parse_axis('phase_lag=-1:1:3'),
                            sweep.parse_axis('d=0.5,1')], **SMALL)
    local = sweep.run_sweep(spec, tmp_path / 'local', max_batch=2)
    distributed = sweep.run_sweep(spec, tmp_path / 'dask', DaskEngine(workers=2), max_batch=2)
    assert (tmp_path / 'local' / 'sweep.csv').read_text() == \
        (tmp_path / 'dask' / 'sweep.csv').read_text()
    assert len(local) == len(distributed) == 6


@pytest.mark.slow
def test_a_controller_sweep_on_dask_worker_processes_is_the_threaded_sweep(tmp_path):
    """Two worker processes of a local Dask cluster, each point one task, against the local
    engine's threads: the same table, byte for byte (a compiled closed loop does not depend
    on the process or thread that runs it)."""
    spec = sweep.ControllerSweepSpec(
        'multileg_ros.example_controllers.phase_feedback:PhaseFeedbackGait',
        [('sigma', [0.0, 1.0]), ('spring_stiffness', [1.0, 1.5])], t_end=12.0,
        perturbation=1e-3)
    threaded = sweep.run_sweep(spec, tmp_path / 'threads', LocalEngine(workers=2), max_batch=1)
    distributed = sweep.run_sweep(spec, tmp_path / 'dask', DaskEngine(workers=2), max_batch=1)
    assert (tmp_path / 'threads' / 'sweep.csv').read_bytes() == \
        (tmp_path / 'dask' / 'sweep.csv').read_bytes()
    assert len(threaded) == len(distributed) == 4
    assert not any(row.get('error') for row in threaded)


@pytest.mark.quick
@pytest.mark.parametrize('axis, message', [
    ('speed=1:2:3', "unknown parameter 'speed'"),
    ('mass=1,2', 'mass is read-only'),
    ('phase_lag=1:2', 'cannot read'),
    ('phase_lag=1:2:0', 'cannot read'),
    ('period=0,1', 'period must be positive'),
    ('N=1,2', 'n_links: values must be whole numbers >= 2'),
    ('c_y=-1', 'drag_across must not be negative'),
    ('amplitude', 'expected NAME=START:STOP:COUNT'),
])
def test_bad_axes_are_refused_before_any_work(tmp_path, axis, message):
    out = tmp_path / 'never'
    result = multileg('sweep', '--axis', axis, '--out', out)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not out.exists()


@pytest.mark.quick
def test_sweep_cli_writes_table_and_figure(tmp_path):
    result = multileg('sweep', '--axis', 'phase_lag=-0.5:0.5:3', '--axis', 'period=4,6',
                      '--t-end', '20', '--out', tmp_path, '--workers', '2')
    assert result.returncode == 0, result.stderr
    assert len(read_csv(tmp_path / 'sweep.csv')) == 6
    assert (tmp_path / 'sweep.png').stat().st_size > 1000
