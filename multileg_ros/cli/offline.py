"""``multileg reproduce`` and ``multileg simulate``: the paper offline, and single runs."""

import sys

import numpy as np

from multileg_ros.cli.common import (add_controller_arguments, add_gait_arguments,
                                     add_model_arguments, add_run_arguments, add_set_argument,
                                     body_and_gait, controller_and_body, prepare_out_dir,
                                     print_metrics_table, report_claims, timed, UsageError,
                                     write_json)
from multileg_ros.core import analysis, gaits


def simulate_from_args(params, gait, args):
    """One run of ``gait`` with the integration options of ``args``, timed on stderr."""
    from multileg_ros.core.simulation import simulate
    try:
        with timed(gait.name):
            return simulate(params, gait, args.t_end, method=args.method, rtol=args.rtol,
                            atol=args.atol, step=args.step,
                            output_interval=args.output_interval,
                            perturbation=args.perturbation, seed=args.seed)
    except (RuntimeError, ValueError) as error:
        raise UsageError(str(error)) from None


def cmd_reproduce(args):
    points = [body_and_gait(args, name) for name in gaits.GAIT_NAMES]
    params = points[0][0]
    gait_list = [gait for _, gait in points]
    out_dir = prepare_out_dir(args.out)
    if args.method == 'RK45':
        from multileg_ros.core.simulation import simulate_many
        # The three bodies together, each with its own adaptive step.
        try:
            with timed(', '.join(gaits.GAIT_NAMES)):
                results = simulate_many(params, gait_list, args.t_end, args.rtol, args.atol,
                                        args.output_interval, perturbation=args.perturbation,
                                        seed=args.seed)
        except (RuntimeError, ValueError) as error:
            raise UsageError(str(error)) from None
    else:
        results = [simulate_from_args(params, gait, args) for gait in gait_list]
    metrics = {result.gait_name: analysis.result_metrics(result, args.threshold)
               for result in results}
    _write_outputs(out_dir, results, metrics, args.format)
    print_metrics_table(metrics)
    report_claims(metrics)
    return 0


def run_controller_from_args(args, controller, params):
    """The closed-loop run of ``controller`` on ``params`` with the integration options of
    ``args`` (RK4 at ``--step``), timed on stderr: a ``ClosedLoopRun``."""
    from multileg_ros.core.controllers import run_controller
    form = args.form == 'compiled'
    if form and controller.compiled_command is None:
        raise UsageError(f'{controller.name} has no compiled form; use --form python')
    try:
        with timed(controller.name):
            run = run_controller(params, controller, args.t_end, args.step, args.perturbation,
                                 args.seed, args.max_force, compiled=form)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return run


def _save_trajectory(out_dir, result, params):
    np.savez_compressed(out_dir / 'trajectory.npz', time=result.time, q=result.q, qd=result.qd,
                        forces=result.forces, **{'params_' + k: v for k, v in
                                                 params.as_dict().items()})


def cmd_simulate(args):
    if (args.gait is None) == (args.controller is None):
        raise UsageError('give --gait or --controller, not '
                         + ('both' if args.gait else 'neither'))
    # Every argument is checked before the output directory is made.
    if args.controller is not None:
        from multileg_ros.core.controllers import steps_per_command
        controller, params = controller_and_body(args)
        try:
            steps_per_command(controller, args.step)
        except ValueError as error:
            raise UsageError(str(error)) from None
    else:
        params, gait = body_and_gait(args, args.gait)
    out_dir = prepare_out_dir(args.out)
    if args.controller is not None:
        run = run_controller_from_args(args, controller, params)
        result = run.result
        if run.error is not None:
            _save_trajectory(out_dir, result, params)
            print(f'wrote {out_dir / "trajectory.npz"} (up to t = {result.time[-1]:g})',
                  file=sys.stderr)
            raise UsageError(str(run.error))
        label = result.label
    else:
        result = simulate_from_args(params, gait, args)
        label = args.gait
    metrics = {label: analysis.result_metrics(result, args.threshold)}
    _save_trajectory(out_dir, result, params)
    _write_outputs(out_dir, [result], metrics, args.format)
    print_metrics_table(metrics)
    return 0


def _write_outputs(out_dir, runs, metrics, image_format):
    from multileg_ros.core.plotting import save_figures
    write_json(out_dir / 'metrics.json', metrics)
    for path in save_figures(runs, out_dir, image_format):
        print(f'wrote {path}', file=sys.stderr)
    print(f'wrote {out_dir / "metrics.json"}', file=sys.stderr)


def register(commands):
    def add_offline_command(name, help_text, handler):
        command = commands.add_parser(name, help=help_text)
        if handler is cmd_simulate:
            command.add_argument('--gait', choices=gaits.GAIT_NAMES)
            add_controller_arguments(command)
        command.add_argument('--out', required=True, help='output directory')
        command.add_argument('--format', choices=('png', 'svg', 'pdf'), default='png')
        add_run_arguments(command)
        add_gait_arguments(command)
        add_model_arguments(command)
        add_set_argument(command, 'set a model or gait parameter, after the options above')
        command.set_defaults(handler=handler)

    add_offline_command('reproduce', "the paper's three gaits, Fig. 2 and 3", cmd_reproduce)
    add_offline_command('simulate', 'one run of one gait', cmd_simulate)
