"""Beyond the paper: ``floquet``, ``sweep``, ``critical``, ``stability-map``, ``continuation``,
``wave-map``."""

import sys
import time

from multileg_ros.cli.common import (add_gait_arguments, add_model_arguments,
                                     add_perturbation_argument, add_set_argument, body_and_gait,
                                     finite_float, parse_settings, positive_float,
                                     prepare_out_dir, SEED, UsageError, whole_number,
                                     write_json)
from multileg_ros.core import gaits
from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.study_parameters import parameter_help

STUDY_HELP = parameter_help()


def cmd_floquet(args):
    from multileg_ros.core.floquet import floquet_analysis
    settings = _study_inputs(lambda: parse_settings(args.set))
    if args.lag is not None:
        if 'phase_lag' in settings:
            raise UsageError('phase_lag is set twice (--lag is --set phase_lag=)')
        settings['phase_lag'] = args.lag
    params, gait = body_and_gait(args, args.gait, settings)
    try:
        result = floquet_analysis(params, gait, args.steps_per_period)
    except (RuntimeError, ValueError) as error:
        raise UsageError(str(error)) from None
    print(f'gait {gait.name}: period {gait.period:g}, phase lag {gait.phase_lag:+.4f} rad')
    print(f'leading Floquet exponent  {result.leading_exponent:+.6f} per unit time '
          f'(step halving changes it by {result.convergence:.1e})')
    print(f'leading mode frequency    {result.leading_frequency:.5f} cycles per unit time '
          f'(modulo 1/period)')
    print(f'periodic walk checked     velocity error {result.periodicity_error:.1e} over '
          'one period')
    print('largest multipliers |mu|: '
          + ' '.join(f'{abs(m):.4f}' for m in result.multipliers[:6]))
    summary = result.as_dict()
    if args.mode:
        summary['mode'] = leading_mode(params, gait, args.steps_per_period)
    if args.json:
        write_json(args.json, {gait.name: summary})
    return 0


def leading_mode(params, gait, steps):
    """The leading Floquet mode as the body performs it, printed (travel, wavelength, joint
    amplitude and phase, frequency) and returned as a dict."""
    from multileg_ros.core.critical import observed_mode
    from multileg_ros.core.floquet import leading_modes
    vector = leading_modes(params, [gait], steps)[0].vector
    mode, frequency = observed_mode(params, gait, vector)
    print_mode('leading mode             ', mode, frequency, ' as the body performs it')
    return {'direction': mode.direction, 'wavelength_links': mode.wavelength_links,
            'frequency': frequency, 'amplitude': mode.amplitude, 'phase': mode.phase}


def cmd_sweep(args):
    """``multileg sweep``: a grid over a gait's and the body's parameters, or with
    ``--controller`` over a controller's and the body's."""
    from multileg_ros.core import plotting, sweep
    try:
        if args.controller is None:
            axes = [sweep.parse_axis(text) for text in args.axis]
            spec = sweep.SweepSpec(axes, args.gait, args.t_end, args.step,
                                   args.output_interval, args.perturbation, args.seed,
                                   fixed=parse_settings(args.set))
        else:
            from multileg_ros.controller_loader import controller_class
            chosen = controller_class(args.controller)
            axes = [sweep.parse_controller_axis(text, chosen) for text in args.axis]
            fixed = {}
            for text in args.set or ():
                name, values = sweep.parse_controller_axis(text, chosen)
                if len(values) != 1:
                    raise ValueError(f'--set {text!r}: one value')
                fixed[name] = values[0]
            spec = sweep.ControllerSweepSpec(args.controller, axes, args.t_end, args.step,
                                             args.perturbation, args.seed, fixed)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if len(axes) > 2:
        print('more than two axes: table only, no figure', file=sys.stderr)
    engine = _engine(args)
    out_dir = prepare_out_dir(args.out)
    started = time.monotonic()
    try:
        rows = sweep.run_sweep(spec, out_dir, engine, args.batch_size, _progress('sweep'))
    except ValueError as error:
        raise UsageError(str(error)) from None
    failed = [row for row in rows if row.get('error')]
    print(f'sweep of {len(rows)} points done in {time.monotonic() - started:.1f} s'
          + (f'; {len(failed)} ended early, the first: {failed[0]["error"]}' if failed else ''),
          file=sys.stderr)
    for path in plotting.plot_sweep(rows, [n for n, _ in axes], out_dir, args.format):
        print(f'wrote {path}', file=sys.stderr)
    print(f'wrote {out_dir / "sweep.csv"}', file=sys.stderr)
    return 0


def _study_inputs(parse):
    """Run ``parse()``; its ValueError is a usage error (before any output exists)."""
    try:
        return parse()
    except ValueError as error:
        raise UsageError(str(error)) from None


def _bracket(text):
    if text is None:
        return None
    parts = text.split(',')
    try:
        low, high = (float(v) for v in parts)
    except ValueError:
        raise ValueError(f'--bracket {text!r}: expected LO,HI') from None
    return low, high


def cmd_critical(args):
    from multileg_ros.core.study_parameters import canonical
    started = time.monotonic()
    # What can be refused without a computation is, before the analysis is loaded.
    fixed = _study_inputs(lambda: parse_settings(args.set))
    _study_inputs(lambda: canonical(args.param))
    bracket = _study_inputs(lambda: _bracket(args.bracket))
    from multileg_ros.core.critical import critical_values, critical_value, nearest_to_paper
    if bracket is not None:
        results = [_study_inputs(lambda: critical_value(args.gait, args.param, bracket, fixed,
                                                        args.steps))]
        print(f'{args.gait} gait, {results[0].parameter} in the given bracket:')
    else:
        results, scan = _study_inputs(lambda: critical_values(args.gait, args.param, fixed,
                                                              args.steps))
        print(f'{args.gait} gait, {results[0].parameter} scanned over {scan.resolution}: '
              f'{len(results)} crossing(s)')
    for result in results:
        _print_critical(result)
    print(f'critical: done in {time.monotonic() - started:.1f} s', file=sys.stderr)
    if args.json:
        write_json(args.json, {**nearest_to_paper(results).as_dict(),
                               'roots': [result.as_dict() for result in results]})
    return 0


def _print_critical(result):
    mode = result.mode
    side = 'above' if result.stable_above else 'below'
    print(f'  {result.parameter} = {result.critical_value:.8g}: the straight walk is stable '
          f'{side} it')
    print(f'    bracket {result.bracket[0]:.6g} ... {result.bracket[1]:.6g} (leading exponent '
          f'{result.exponents_at_bracket[0]:+.4g} ... {result.exponents_at_bracket[1]:+.4g})')
    print(f'    critical multiplier |mu| = {result.multiplier_abs:.9f}, angle '
          f'{result.multiplier_angle:.5f} rad: {result.type}')
    print_mode('    critical mode:', mode, result.frequency)


def print_mode(label, mode, frequency, where=''):
    """A mode's lines: its travel, wavelength and frequency, each joint's amplitude and
    phase."""
    wavelength = ('' if mode.wavelength_links is None
                  else f', wavelength {mode.wavelength_links:.3g} links')
    print(f'{label} {mode.direction}{wavelength}, {frequency:.4g} cycles per unit time{where}')
    print('    joint amplitude ' + ' '.join(f'{a:.2f}' for a in mode.amplitude))
    print('    joint phase     ' + ' '.join(f'{p:+.2f}' for p in mode.phase))


def cmd_stability_map(args):
    from multileg_ros.core.study_parameters import default_value, parse_axis, require_continuous

    def parse():
        x_axis, y_axis = parse_axis(args.x, min_count=2), parse_axis(args.y, min_count=2)
        require_continuous(y_axis[0])
        return x_axis, y_axis, parse_settings(args.set)
    x_axis, y_axis, fixed = _study_inputs(parse)
    from multileg_ros.core import plotting, sweep
    from multileg_ros.core.critical import trace_boundary
    from multileg_ros.core.tables import write_csv
    spec = _study_inputs(lambda: sweep.SweepSpec([x_axis, y_axis], args.gait,
                                                 exponent_only=True, floquet_steps=args.steps,
                                                 fixed=fixed))
    x_name, y_name = x_axis[0], y_axis[0]
    engine = _engine(args)
    out_dir = prepare_out_dir(args.out)
    started = time.monotonic()
    try:
        rows = sweep.run_sweep(spec, out_dir, engine, args.batch_size, _progress('map'),
                               table='map.csv')
    except ValueError as error:
        raise UsageError(str(error)) from None
    boundary = trace_boundary(args.gait, x_name, y_name, rows, spec.fixed, args.steps)
    write_csv(out_dir / 'boundary.csv', [x_name, y_name], boundary)
    paper = tuple(spec.fixed.get(n, default_value(args.gait, n)) for n in (x_name, y_name))
    plotting.plot_stability_map(rows, boundary, x_name, y_name, paper, out_dir / 'map.png',
                                f'{args.gait} gait')
    print(f'stability map of {len(rows)} points and {len(boundary)} boundary points done in '
          f'{time.monotonic() - started:.1f} s', file=sys.stderr)
    for name in ('map.csv', 'boundary.csv', 'map.png'):
        print(f'wrote {out_dir / name}', file=sys.stderr)
    return 0


def cmd_wave_map(args):
    """``multileg wave-map``: the direct and the retrograde wave on one grid, which undulates
    the body more, and where that flips."""
    from multileg_ros.core import plotting, sweep, wave_contest
    from multileg_ros.core.tables import write_csv

    def parse():
        axes = [sweep.parse_axis(args.x), sweep.parse_axis(args.y)]
        fixed = parse_settings(args.set)
        if 'phase_lag' in fixed:
            raise ValueError('phase_lag is the lag of both waves here: give its magnitude '
                             'with --lag, or as an axis')
        lag_axis = any(name == 'phase_lag' for name, _ in axes)
        if lag_axis and any(value < 0 for name, values in axes if name == 'phase_lag'
                            for value in values):
            raise ValueError('a phase_lag axis gives magnitudes: the wave signs them')

        def signed(sign):
            return [(name, [sign * v for v in values] if name == 'phase_lag' else values)
                    for name, values in axes]
        return axes, [sweep.SweepSpec(signed(sign), name, args.t_end, args.step,
                                      args.output_interval, args.perturbation, args.seed,
                                      fixed=fixed if lag_axis else
                                      {**fixed, 'phase_lag': sign * abs(args.lag)})
                      for name, sign in (('direct', 1.0), ('retrograde', -1.0))]
    axes, specs = _study_inputs(parse)
    x_name, y_name = (name for name, _ in axes)
    engine = _engine(args)
    out_dir = prepare_out_dir(args.out)
    started = time.monotonic()
    rows = {}
    for spec in specs:
        try:
            rows[spec.gait_name] = sweep.run_sweep(spec, out_dir / spec.gait_name, engine,
                                                   args.batch_size,
                                                   _progress(spec.gait_name))
        except ValueError as error:
            raise UsageError(str(error)) from None
    # The retrograde sweep ran at the negated lags of a phase_lag axis: the same magnitudes.
    rows['retrograde'] = [{**row, **({'phase_lag': -row['phase_lag']}
                                     if 'phase_lag' in (x_name, y_name) else {})}
                          for row in rows['retrograde']]
    compared = wave_contest.compare_waves(rows['direct'], rows['retrograde'], x_name, y_name)
    boundary = wave_contest.flip_boundary(compared, x_name, y_name)
    write_csv(out_dir / 'waves.csv', list(compared[0]), compared)
    write_csv(out_dir / 'flip.csv', [x_name, y_name], boundary)
    lag = ('' if 'phase_lag' in (x_name, y_name)
           else f'lag {abs(args.lag):.4g} rad, signed by the wave; ')
    plotting.plot_wave_contest(compared, boundary, x_name, y_name,
                               out_dir / f'waves.{args.format}',
                               lag + ', '.join(f'{name} {value:g}' for name, value in
                                               sorted(parse_settings(args.set).items())
                                               if not isinstance(value, str)))
    print(f'{x_name:>14} {y_name:>14}  late amplitude [rad]   growth rate         more')
    print(f'{"":>14} {"":>14}  direct  retrograde     direct  retrograde')
    for row in compared:
        growth = [row[f'{name}_growth_rate'] for name in ('direct', 'retrograde')]
        print(f'{row[x_name]:>14.6g} {row[y_name]:>14.6g}  {row["direct_late_amplitude"]:6.3f}'
              f'  {row["retrograde_late_amplitude"]:10.3f}  '
              + '  '.join('      None' if g is None else f'{g:+9.4f}' for g in growth)
              + f'  {row["more_undulating"]}')
    counts = {name: sum(row['more_undulating'] == name for row in compared)
              for name in ('direct', 'retrograde')}
    print(f'the direct wave undulates more at {counts["direct"]} of {len(compared)} points, '
          f'the retrograde at {counts["retrograde"]}')
    for x, y in boundary:
        print(f'  equal late amplitudes at {x_name} = {x:.6g}, {y_name} = {y:.6g}')
    print(f'wave map of {len(compared)} points, both waves, done in '
          f'{time.monotonic() - started:.1f} s', file=sys.stderr)
    for name in ('waves.csv', 'flip.csv', f'waves.{args.format}'):
        print(f'wrote {out_dir / name}', file=sys.stderr)
    return 0


def cmd_continuation(args):
    from multileg_ros.core.study_parameters import parse_axis, require_continuous

    def parse():
        axis = parse_axis(args.param, min_count=2)
        require_continuous(axis[0])
        return axis, parse_settings(args.set)
    axis, fixed = _study_inputs(parse)
    from multileg_ros.core import plotting
    from multileg_ros.core.continuation import continuation
    from multileg_ros.core.tables import write_csv
    out_dir = prepare_out_dir(args.out)
    started = time.monotonic()
    branch = _study_inputs(lambda: continuation(args.gait, axis, fixed, args.t_settle,
                                                args.t_measure, perturbation=args.perturbation,
                                                seed=args.seed))
    write_csv(out_dir / 'branch.csv',
              [branch.parameter, 'leading_exponent', 'amplitude_up', 'speed_up',
               'amplitude_down', 'speed_down'],
              zip(branch.values, branch.exponents, branch.amplitude_up, branch.speed_up,
                  branch.amplitude_down, branch.speed_down))
    unsettled = [value for value, up, down in zip(branch.values, branch.settled_up,
                                                  branch.settled_down) if not (up and down)]
    write_json(out_dir / 'branch.json',
               {'gait': args.gait, 'parameter': branch.parameter, 'verdict': branch.verdict,
                'bifurcation': branch.bifurcation,
                'critical_value': branch.critical_value,
                'fitted_exponent': branch.fitted_exponent,
                'onset_from_branch': branch.onset_from_branch,
                'hysteresis_width': branch.hysteresis_width, 'unsettled_values': unsettled})
    plotting.plot_branch(branch, out_dir / 'branch.png', f'{args.gait} gait')
    print(f'{args.gait} gait along {branch.parameter}: {branch.verdict}')
    if branch.critical_value is not None:
        print(f'  boundary (Floquet) {branch.parameter} = {branch.critical_value:.8g}')
    if branch.fitted_exponent is not None:
        print(f'  amplitude ~ distance^{branch.fitted_exponent:.3f} (1/2 expected); the '
              f'branch extrapolates to zero at {branch.onset_from_branch:.6g}')
    if branch.hysteresis_width is not None:
        print(f'  hysteresis over {branch.hysteresis_width:.4g} in {branch.parameter}')
    print(f'continuation of {len(branch.values)} points, both ways, done in '
          f'{time.monotonic() - started:.1f} s', file=sys.stderr)
    for name in ('branch.csv', 'branch.json', 'branch.png'):
        print(f'wrote {out_dir / name}', file=sys.stderr)
    return 0


def _engine(args):
    """The engine asked for (a scheduler address implies Dask), checked to be there."""
    if args.scheduler or args.engine == 'dask':
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError("the dask engine needs dask.distributed: pip install "
                             "'multileg_ros[dask]'") from None
        from multileg_ros.dask_engine import DaskEngine
        return DaskEngine(args.scheduler, args.workers)
    from multileg_ros.core.engines import LocalEngine
    return LocalEngine(args.workers)


def _progress(label):
    def progress(done, total):
        print(f'{label}: {done} / {total} points', file=sys.stderr, flush=True)
    return progress


def add_grid_run_arguments(parser, samples_help, bodies):
    """How each run of a grid study is integrated (``--t-end``, ``--step``,
    ``--output-interval``, ``--perturbation``, ``--seed``), where it runs (the engine's
    options, ``bodies``: what a batch runs) and ``--format`` of its pictures."""
    parser.add_argument('--t-end', type=positive_float, default=DEFAULTS.t_end)
    parser.add_argument('--step', type=positive_float, default=DEFAULTS.step, help='RK4 step')
    parser.add_argument('--output-interval', type=positive_float,
                        default=DEFAULTS.study_output_interval, help=samples_help)
    add_perturbation_argument(parser, DEFAULTS.sweep_perturbation)
    parser.add_argument('--seed', type=SEED, default=0)
    add_engine_arguments(parser, bodies)
    parser.add_argument('--format', choices=('png', 'svg', 'pdf'), default='png')


def study_command(commands, name, help_text):
    """A sub-command of the stability studies: a gait to study, other parameters set."""
    parser = commands.add_parser(name, help=help_text)
    parser.add_argument('--gait', choices=gaits.GAIT_NAMES, required=True)
    add_set_argument(parser, "fix another study parameter (default: the paper's value)")
    return parser


def add_engine_arguments(parser, bodies='bodies'):
    """``--engine``, ``--scheduler``, ``--workers`` and ``--batch-size``, alike for every
    study that runs batches (``bodies``: what a batch runs, for the help)."""
    parser.add_argument('--engine', choices=('local', 'dask'), default='local',
                        help=f'local: the batches one after the other here, the {bodies} of '
                             'each on threads over the cores; dask: each batch one task of a '
                             'Dask cluster')
    parser.add_argument('--scheduler', help='address of a Dask scheduler (implies dask)')
    parser.add_argument('--workers', type=whole_number(1), default=None,
                        help=f'local: threads over a batch\'s {bodies} (default: the cores); '
                             'dask without --scheduler: worker processes of a local cluster '
                             '(default 1); dask with --scheduler: the workers to spread over '
                             '(the points are cut into at least this many batches; default 1: '
                             'batches of --batch-size)')
    parser.add_argument('--batch-size', type=whole_number(1), default=50,
                        help='points integrated together in one batch')


def register(commands):

    floquet = commands.add_parser('floquet', help='stability of the straight walk')
    floquet.add_argument('--gait', choices=gaits.GAIT_NAMES, required=True)
    floquet.add_argument('--lag', type=finite_float, default=None,
                         help='signed phase lag per link [rad]: --set phase_lag= spelt '
                              'shorter')
    floquet.add_argument('--steps-per-period', type=whole_number(4),
                         default=DEFAULTS.floquet_steps)
    floquet.add_argument('--mode', action='store_true',
                         help='also the leading mode as the body performs it: whether it '
                              'travels head to tail or tail to head, its wavelength, each '
                              "joint's amplitude and phase, its frequency")
    floquet.add_argument('--json', help='write the result to this file')
    add_gait_arguments(floquet)
    add_model_arguments(floquet)
    add_set_argument(floquet, 'set a model or gait parameter, after the options above')
    floquet.set_defaults(handler=cmd_floquet)

    sweep = commands.add_parser('sweep', help='parameter study over a grid')
    sweep.add_argument('--axis', action='append', required=True,
                       help='NAME=START:STOP:COUNT or NAME=V1,V2,... with NAME one of '
                            + STUDY_HELP + '; give it once or twice')
    add_set_argument(sweep, "fix another study parameter (default: the paper's value)")
    sweep.add_argument('--out', required=True, help='output directory (resumable)')
    sweep.add_argument('--gait', choices=gaits.GAIT_NAMES, default='direct',
                       help='base gait (a phase_lag axis sets the lag and its sign)')
    sweep.add_argument('--controller', metavar='module:Class|path.py:Class',
                       help='sweep a closed loop instead of a gait: an --axis or --set named '
                            "as one of the controller's parameters sets it (its compiled "
                            'form runs where it has one)')
    add_grid_run_arguments(sweep, 'spacing of the samples a gait sweep keeps',
                           'bodies (gaits or closed loops)')
    sweep.set_defaults(handler=cmd_sweep)

    critical = study_command(commands, 'critical', 'where the straight walk turns unstable')
    critical.add_argument('--param', required=True, help='the parameter: ' + STUDY_HELP)
    critical.add_argument('--bracket', metavar='LO,HI',
                          help='refine the one crossing between LO and HI (either order, '
                               'negative values allowed). Default: scan and report every '
                               'crossing: phase_lag over -pi ... pi at most 0.02 rad apart '
                               '(finds every stable or unstable window at least 0.02 rad '
                               'wide); '
                               "other parameters from 1/16 to 16 times the paper's value, "
                               'neighbours at most 2 %% apart (finds every window wider than '
                               '2 %% of its upper end)')
    critical.add_argument('--steps', type=whole_number(4), default=DEFAULTS.floquet_steps,
                          help='RK4 steps per forcing period of the roots (the scan grid: '
                               f'{DEFAULTS.scan_steps})')
    critical.add_argument('--json', help='write the result to this file')
    critical.set_defaults(handler=cmd_critical)

    stability_map = study_command(commands, 'stability-map',
                                  'leading exponent on a grid and the neutral curve')
    stability_map.add_argument('--x', required=True, metavar='NAME=START:STOP:COUNT')
    stability_map.add_argument('--y', required=True, metavar='NAME=START:STOP:COUNT')
    stability_map.add_argument('--out', required=True, help='output directory (resumable)')
    stability_map.add_argument('--steps', type=whole_number(4), default=DEFAULTS.scan_steps,
                               help='RK4 steps per forcing period, of the grid and of the '
                                    'boundary')
    add_engine_arguments(stability_map, 'Floquet analyses')
    stability_map.set_defaults(handler=cmd_stability_map)

    waves = commands.add_parser(
        'wave-map', help='the direct and the retrograde wave on one grid: which undulates the '
                         'body more, and the curve where that flips')
    waves.add_argument('--x', required=True, metavar='NAME=START:STOP:COUNT',
                       help='the first parameter: ' + STUDY_HELP + ' (phase_lag: magnitudes, '
                            'signed by each wave)')
    waves.add_argument('--y', required=True, metavar='NAME=START:STOP:COUNT',
                       help='the second parameter, along which the flip is sought')
    add_set_argument(waves, "fix another study parameter (default: the paper's value)")
    waves.add_argument('--lag', type=finite_float, default=gaits.PAPER_PHASE_LAG,
                       help='phase lag between neighbouring links [rad], a magnitude: '
                            '+|lag| for the direct wave, -|lag| for the retrograde')
    waves.add_argument('--out', required=True,
                       help='output directory (resumable: a sweep of each wave in it)')
    add_grid_run_arguments(waves, 'spacing of the samples each run keeps', 'bodies')
    waves.set_defaults(handler=cmd_wave_map)

    branch = study_command(commands, 'continuation',
                           'the saturated undulation across the boundary')
    branch.add_argument('--param', required=True, metavar='NAME=START:STOP:COUNT')
    branch.add_argument('--out', required=True, help='output directory')
    branch.add_argument('--t-settle', type=positive_float, default=DEFAULTS.continuation_settle,
                        help='time each point runs before it is measured')
    branch.add_argument('--t-measure', type=positive_float,
                        default=DEFAULTS.continuation_measure,
                        help='time over which amplitude and speed are measured')
    add_perturbation_argument(branch, DEFAULTS.continuation_perturbation,
                              'joint-angle perturbation of the first start [rad]')
    branch.add_argument('--seed', type=SEED, default=0)
    branch.set_defaults(handler=cmd_continuation)
