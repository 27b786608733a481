"""Parameter studies: a grid over gait and body parameters, run in batches, resumable.

Points that share a body (all body parameters equal) are integrated together as one batch
(:func:`multileg_ros.core.simulation.simulate_batch`, its bodies in parallel over the cores),
and their Floquet exponents come from one batched monodromy computation. Batches are
independent tasks: run here one after the other, or on a Dask cluster. Every finished point is
appended to ``points.jsonl`` in the output directory, so an interrupted sweep started again
skips what is done.

Cost of transport (dimensionless): mean power delivered by the leg forces divided by the total
weight-equivalent force ``N m g`` (``g* = 1``) times the mean head speed, both over the last
quarter of the run.
"""

from dataclasses import dataclass
import itertools
import json
import math
from pathlib import Path

import numpy as np

from multileg_ros.core import floquet
from multileg_ros.core.analysis import largest_late_amplitude
from multileg_ros.core.simulation import initial_state, simulate_batch
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.study_parameters import parse_axis, parse_values, PARAMETERS, study_point

__all__ = ['AXES', 'parse_axis', 'SweepSpec', 'run_batch', 'run_sweep', 'write_table',
           'ControllerSweepSpec', 'parse_controller_axis', 'run_controller_sweep',
           'metric_row',
           'write_csv', 'COLUMNS']

AXES = PARAMETERS
COLUMNS = METRIC_COLUMNS = ('leading_exponent', 'late_amplitude', 'late_head_speed',
                            'mean_power', 'cost_of_transport', 'onset_time', 'growth_rate')
EXPONENT_COLUMNS = ('leading_exponent',)
FLOQUET_STEPS = 200


def check_axes(axes, fixed):
    """Refuse a sweep without an axis, with an axis given twice, or one also fixed."""
    names = [name for name, _ in axes]
    if not names:
        raise ValueError('give at least one --axis')
    if len(set(names)) != len(names):
        raise ValueError(f'an axis is given twice: {", ".join(names)}')
    overlap = set(fixed or {}) & set(names)
    if overlap:
        raise ValueError(f'{sorted(overlap)[0]} is both an axis and set')


@dataclass
class SweepSpec:
    """What a sweep computes.  Building it validates every point."""

    axes: list
    gait_name: str = 'direct'
    t_end: float = 600.0
    step: float = 0.01
    output_interval: float = 0.1
    perturbation: float = 1e-6
    seed: int = 0
    exponent_only: bool = False
    floquet_steps: int = FLOQUET_STEPS
    fixed: dict = None

    def __post_init__(self):
        check_axes(self.axes, self.fixed)
        for _, values in self.points():
            self.point_of(values)

    @classmethod
    def from_dict(cls, data):
        """The spec of :meth:`as_dict` (what travels to worker processes)."""
        return cls(**{**data, 'axes': [tuple(axis) for axis in data['axes']]})

    def as_dict(self):
        return {'axes': [[n, list(v)] for n, v in self.axes], 'gait_name': self.gait_name,
                't_end': self.t_end, 'step': self.step, 'output_interval': self.output_interval,
                'perturbation': self.perturbation, 'seed': self.seed,
                'exponent_only': self.exponent_only, 'floquet_steps': self.floquet_steps,
                'fixed': dict(self.fixed or {})}

    def points(self):
        """``[(index, {axis: value})]`` over the grid."""
        names = [name for name, _ in self.axes]
        grid = itertools.product(*[values for _, values in self.axes])
        return [(index, dict(zip(names, values))) for index, values in enumerate(grid)]

    def point_of(self, values):
        """The body and gait at a grid point (the fixed values, then the axes')."""
        return study_point(self.gait_name, {**(self.fixed or {}), **values})

    @property
    def columns(self):
        """The metrics each row holds."""
        return EXPONENT_COLUMNS if self.exponent_only else METRIC_COLUMNS

    def batches(self, max_batch=50, skip=(), workers=1):
        """Points grouped by body, split evenly into chunks of at most ``max_batch``.

        A group is cut into at least ``workers`` chunks when it has that many points, so
        that every worker gets a share.
        """
        groups = {}
        for index, values in self.points():
            if index in skip:
                continue
            groups.setdefault(self.point_of(values)[0], []).append((index, values))
        chunks = []
        for members in groups.values():
            count = max(math.ceil(len(members) / max_batch),
                        min(workers, len(members)) if len(groups) < workers else 1)
            bounds = np.linspace(0, len(members), count + 1).round().astype(int)
            chunks += [members[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
        return chunks


def run_batch(spec_dict, members):
    """Simulate and analyse one batch of points (same body); returns one row per point.

    A plain function of plain data, so that process pools and Dask can ship it.
    """
    spec = SweepSpec.from_dict(spec_dict)
    points = [spec.point_of(values) for _, values in members]
    params = points[0][0]
    gait_list = [gait for _, gait in points]
    exponents = [exponent for exponent, _, _ in
                 floquet.leading_modes(params, gait_list, spec.floquet_steps)]
    if spec.exponent_only:
        return [{'index': index, **values, 'leading_exponent': exponent}
                for (index, values), exponent in zip(members, exponents)]
    states0 = np.stack([initial_state(params, perturbation=spec.perturbation, seed=spec.seed)
                        for _ in members])
    result = simulate_batch(params, gait_list, spec.t_end, spec.step, spec.output_interval,
                            states0=states0)
    return [metric_row(index, values, exponent, result.metrics(b), params)
            for b, ((index, values), exponent) in enumerate(zip(members, exponents))]


def metric_row(index, values, exponent, metrics, params):
    """One row of a sweep table: the point, its leading exponent and its run's metrics."""
    speed = metrics['late_head_speed']
    return {'index': index, **values, 'leading_exponent': exponent,
            'late_amplitude': largest_late_amplitude(metrics),
            'late_head_speed': speed, 'mean_power': metrics['mean_power'],
            'cost_of_transport': metrics['mean_power'] / (params.total_mass * speed)
            if speed > 0 else math.inf,
            'onset_time': metrics['onset_time'], 'growth_rate': metrics['growth_rate']}


def _check_manifest(out_dir, spec):
    manifest = out_dir / 'sweep.json'
    wanted = spec.as_dict()
    if manifest.exists():
        if json.loads(manifest.read_text()) != json.loads(json.dumps(wanted)):
            raise ValueError(f'{out_dir} holds a different sweep (sweep.json differs); '
                             'choose another --out')
    else:
        manifest.write_text(json.dumps(wanted, indent=2) + '\n')


def finished_points(out_dir):
    """Rows already computed in ``out_dir/points.jsonl`` (a torn last line is ignored)."""
    path = Path(out_dir) / 'points.jsonl'
    rows = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row['index']] = row
    return rows


def run_sweep(spec, out_dir, engine='local', workers=None, scheduler=None, max_batch=50,
              progress=None, table='sweep.csv'):
    """Run (or finish) a sweep into ``out_dir``; returns all rows sorted by point index.

    Parameters
    ----------
    engine : {'local', 'dask'}
        ``local``: the batches one after the other in this process, each batch's bodies in
        parallel over all cores; ``dask``: the batches as tasks of a ``dask.distributed``
        cluster at ``scheduler``, or of a LocalCluster of ``workers`` processes when it is
        None.
    """
    if engine not in ('local', 'dask'):
        raise ValueError(f"unknown engine {engine!r}; choose 'local' or 'dask'")
    workers = workers or 1

    def run_pending(done, collect):
        batches = spec.batches(max_batch, skip=set(done),
                               workers=workers if engine == 'dask' else 1)
        spec_dict = spec.as_dict()
        if engine == 'local' or not batches:
            for members in batches:
                collect(run_batch(spec_dict, members))
        else:
            _run_on_dask(spec_dict, batches, scheduler, workers, collect)

    return _resumable(spec, out_dir, run_pending, progress, table, spec.columns)


def _resumable(spec, out_dir, run_pending, progress, table, columns):
    """The frame of a resumable sweep: the points ``points.jsonl`` holds are kept,
    ``run_pending(done, collect)`` computes the others and hands their rows to ``collect``
    (appended at once), and the table holds them all, sorted by point index."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _check_manifest(out_dir, spec)
    done = finished_points(out_dir)
    total = len(spec.points())
    with open(out_dir / 'points.jsonl', 'a') as sink:
        def collect(rows):
            for row in rows:
                sink.write(json.dumps(row) + '\n')
                done[row['index']] = row
            sink.flush()
            if progress:
                progress(len(done), total)

        if progress:
            progress(len(done), total)
        run_pending(done, collect)
    rows = [done[i] for i in sorted(done)]
    write_table(out_dir / table, rows, [name for name, _ in spec.axes], columns)
    return rows


def _run_on_dask(spec_dict, batches, scheduler, workers, collect):
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(run_batch, spec_dict, m, pure=False) for m in batches]
        for future in as_completed(futures):
            collect(future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass
class ControllerSweepSpec:
    """A sweep over a controller's parameters (and the body's): each point one closed-loop
    run (:func:`multileg_ros.core.controllers.run_controller`, the compiled form where the
    controller has one) and the Floquet exponent of its straight walk
    (:func:`multileg_ros.core.closed_loop.closed_loop_floquet`, where it has a compiled form
    and a ``period``)."""

    controller: str
    axes: list
    t_end: float = 600.0
    step: float = 0.01
    perturbation: float = 1e-6
    seed: int = 0
    fixed: dict = None

    def __post_init__(self):
        from multileg_ros.core.controllers import controller_class
        self.controller_class = controller_class(self.controller)
        check_axes(self.axes, self.fixed)
        for _, values in self.points():
            self.point_of(values)

    def as_dict(self):
        return {'controller': self.controller, 'axes': [[n, list(v)] for n, v in self.axes],
                't_end': self.t_end, 'step': self.step, 'perturbation': self.perturbation,
                'seed': self.seed, 'fixed': dict(self.fixed or {})}

    points = SweepSpec.points

    def point_of(self, values):
        """The controller and the body at a grid point (the fixed values, then the axes');
        a name of the controller's parameters sets it, any other a body parameter."""
        from multileg_ros.core.controllers import resolve_parameter
        chosen = self.controller_class
        controller_values, body_values = {}, {}
        for name, value in {**(self.fixed or {}), **values}.items():
            name, of_controller = resolve_parameter(name, chosen)
            (controller_values if of_controller else body_values)[name] = value
        body = ChainParameters(**body_values)
        return chosen(body.n_links, **controller_values), body


def parse_controller_axis(text, chosen):
    """``NAME=START:STOP:COUNT`` or ``NAME=V1,V2,...`` of a parameter of the controller class
    ``chosen`` or of the body (see :func:`multileg_ros.core.controllers.resolve_parameter`)."""
    from multileg_ros.core.controllers import resolve_parameter
    name, separator, values = text.partition('=')
    if not separator:
        raise ValueError(f'--axis {text!r}: give NAME=START:STOP:COUNT or NAME=V1,V2,...')
    name, _ = resolve_parameter(name, chosen)
    return name, parse_values(name, values.strip())


def run_controller_point(spec, index, values):
    """The row of one point of a :class:`ControllerSweepSpec`."""
    from multileg_ros.core.closed_loop import closed_loop_floquet
    from multileg_ros.core.controllers import run_controller
    controller, body = spec.point_of(values)
    compiled = controller.compiled_command is not None
    run = run_controller(body, controller, spec.t_end, spec.step, spec.perturbation,
                         spec.seed, compiled=compiled)
    exponent = None
    if compiled and hasattr(controller, 'period'):
        exponent = closed_loop_floquet(body, controller, controller.period, spec.step,
                                       workers=1).leading_exponent
    if run.error is not None:
        return {'index': index, **values, 'leading_exponent': exponent,
                'error': str(run.error)}
    return metric_row(index, values, exponent, run.result.metrics(), body)


def run_controller_sweep(spec, out_dir, workers=None, progress=None, table='sweep.csv'):
    """Run (or finish) a controller sweep into ``out_dir`` (``points.jsonl``, then the table),
    the points on ``workers`` threads (the compiled loop runs without the GIL); returns all
    rows sorted by point index."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    def run_pending(done, collect):
        todo = [(index, values) for index, values in spec.points() if index not in done]
        with ThreadPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            futures = [pool.submit(run_controller_point, spec, index, values)
                       for index, values in todo]
            for future in futures:
                collect([future.result()])

    return _resumable(spec, out_dir, run_pending, progress, table, METRIC_COLUMNS)


def write_table(path, rows, axis_names, metric_columns=METRIC_COLUMNS):
    """A tidy CSV: one row per point, the axes then the metrics."""
    write_csv(path, ['index'] + list(axis_names) + list(metric_columns), rows)


def write_csv(path, columns, rows):
    """A CSV file: the header ``columns``, then one line per row.

    Parameters
    ----------
    rows : iterable of dict or of sequence
        A dict gives the value of each column (a missing one or ``None``: empty); a sequence
        gives the columns in order.
    """
    import csv
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        for row in rows:
            if isinstance(row, dict):
                row = [row.get(column) for column in columns]
            writer.writerow(['' if value is None else value for value in row])


def plot_sweep(rows, axis_names, out_dir, image_format='png'):
    """Moved to :func:`multileg_ros.core.plotting.plot_sweep` (this name works for one more
    release)."""
    import warnings
    from multileg_ros.core import plotting
    warnings.warn('multileg_ros.core.sweep.plot_sweep is now '
                  'multileg_ros.core.plotting.plot_sweep', DeprecationWarning, stacklevel=2)
    return plotting.plot_sweep(rows, axis_names, out_dir, image_format)
