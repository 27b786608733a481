"""``multileg floquet`` and ``multileg sweep``: beyond the paper."""

import sys
import time

from multileg_ros.cli.common import (add_gait_arguments, add_model_arguments, finite_float,
                                     gait_from_args, model_from_args, non_negative_float,
                                     positive_float, prepare_out_dir, SEED, UsageError,
                                     whole_number, write_json)
from multileg_ros.core import gaits



def cmd_floquet(args):
    from multileg_ros.core.floquet import floquet_analysis
    params = model_from_args(args)
    gait = gait_from_args(args.gait, args)
    if args.lag is not None:
        gait = gait.with_values(phase_lag=args.lag, name=f'lag {args.lag:+.4f}')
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
    if args.json:
        write_json(args.json, {gait.name: result.as_dict()})
    return 0


def cmd_sweep(args):
    from multileg_ros.core import sweep
    try:
        axes = [sweep.parse_axis(text) for text in args.axis]
        spec = sweep.SweepSpec(axes, args.gait, args.t_end, args.step, args.output_interval,
                               args.perturbation, args.seed)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if len(axes) > 2:
        print('more than two axes: table only, no figure', file=sys.stderr)
    engine = 'dask' if args.scheduler or args.engine == 'dask' else args.engine
    if engine == 'dask':
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError("the dask engine needs dask.distributed: pip install "
                             "'multileg_ros[dask]'") from None
    out_dir = prepare_out_dir(args.out)
    started = time.monotonic()

    def progress(done, total):
        print(f'sweep: {done} / {total} points', file=sys.stderr, flush=True)

    try:
        rows = sweep.run_sweep(spec, out_dir, engine, args.workers, args.scheduler,
                               args.batch_size, progress)
    except ValueError as error:
        raise UsageError(str(error)) from None
    print(f'sweep of {len(rows)} points done in {time.monotonic() - started:.1f} s',
          file=sys.stderr)
    for path in sweep.plot_sweep(rows, [n for n, _ in axes], out_dir, args.format):
        print(f'wrote {path}', file=sys.stderr)
    print(f'wrote {out_dir / "sweep.csv"}', file=sys.stderr)
    return 0


def register(commands):

    floquet = commands.add_parser('floquet', help='stability of the straight walk')
    floquet.add_argument('--gait', choices=gaits.GAIT_NAMES, required=True)
    floquet.add_argument('--lag', type=finite_float, default=None,
                         help="signed phase lag per link [rad], overriding the gait's sign")
    floquet.add_argument('--steps-per-period', type=whole_number(4), default=600)
    floquet.add_argument('--json', help='write the result to this file')
    add_gait_arguments(floquet)
    add_model_arguments(floquet)
    floquet.set_defaults(handler=cmd_floquet)

    sweep = commands.add_parser('sweep', help='parameter study over a grid')
    sweep.add_argument('--axis', action='append', required=True,
                       help='NAME=START:STOP:COUNT or NAME=V1,V2,... with NAME one of '
                            'phase_lag, period, amplitude, spring_stiffness (k), '
                            'damper_coefficient (d), drag_across (c_y), n_links (N); '
                            'give it once or twice')
    sweep.add_argument('--out', required=True, help='output directory (resumable)')
    sweep.add_argument('--gait', choices=gaits.GAIT_NAMES, default='direct',
                       help='base gait (a phase_lag axis sets the lag and its sign)')
    sweep.add_argument('--t-end', type=positive_float, default=600.0)
    sweep.add_argument('--step', type=positive_float, default=0.01, help='RK4 step')
    sweep.add_argument('--output-interval', type=positive_float, default=0.1)
    sweep.add_argument('--perturbation', type=non_negative_float, default=1e-6)
    sweep.add_argument('--seed', type=SEED, default=0)
    sweep.add_argument('--engine', choices=('local', 'dask'), default='local',
                       help='local: batches in this process, each over all cores; dask: '
                            'batches as tasks of a Dask cluster')
    sweep.add_argument('--scheduler', help='address of a Dask scheduler (implies dask)')
    sweep.add_argument('--workers', type=whole_number(1), default=None,
                       help='worker processes of a local Dask cluster (default 1)')
    sweep.add_argument('--batch-size', type=whole_number(1), default=50,
                       help='points integrated together in one task')
    sweep.add_argument('--format', choices=('png', 'svg', 'pdf'), default='png')
    sweep.set_defaults(handler=cmd_sweep)
