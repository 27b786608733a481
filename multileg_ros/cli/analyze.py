"""``multileg analyze`` and ``plot``: metrics and figures of recorded runs."""

from dataclasses import replace
import sys

from multileg_ros.cli.common import (positive_float, prepare_out_dir, print_metrics_table,
                                     UsageError, write_json)
from multileg_ros.core import analysis


def _read_runs(paths):
    from multileg_ros.ros.bags import BagError, read_run
    runs = []
    for path in paths:
        try:
            runs.append(read_run(path))
        except BagError as error:
            raise UsageError(str(error)) from None
    return runs


def _unique_labels(runs):
    labels = {}
    for run in runs:
        label = run.label
        if label in labels:
            label = f'{label} ({run.settings["bag"]})'
        labels[label] = run
    return labels


def _model_params_of(link_length, n_links):
    from multileg_ros.core.model import ChainParameters
    try:
        return ChainParameters(n_links=n_links, link_length=link_length)
    except ValueError as error:
        raise UsageError(str(error)) from None


def _with_link_length(run, link_length):
    return replace(run, params=_model_params_of(link_length, run.params.n_links))


def read_bag_run(path, link_length):
    """The run recorded in the bag at ``path``, with a body of ``link_length``."""
    return _with_link_length(_read_runs([path])[0], link_length)


def metrics_of_bags(paths, args):
    """The metrics of each bag's run, with the body of ``--link-length``; and the runs."""
    runs = _unique_labels(_read_runs(paths))
    return {label: _with_link_length(run, args.link_length).metrics(args.threshold)
            for label, run in runs.items()}, runs


def cmd_analyze(args):
    metrics, _ = metrics_of_bags(args.bags, args)
    print_metrics_table(metrics)
    if args.json:
        write_json(args.json, metrics)
        print(f'wrote {args.json}', file=sys.stderr)
    return 0


def cmd_plot(args):
    out_dir = prepare_out_dir(args.out)
    save_run_figures(_unique_labels(_read_runs(args.bags)), out_dir, args.format)
    return 0


def save_run_figures(runs, out_dir, image_format):
    """Fig. 2 and Fig. 3 of recorded runs (``{label: run}``), each file named."""
    from multileg_ros.core.plotting import save_figures
    labelled = [replace(run, gait_name=label) for label, run in runs.items()]
    for path in save_figures(labelled, out_dir, image_format):
        print(f'wrote {path}', file=sys.stderr)


def add_analysis_options(parser):
    parser.add_argument('--threshold', type=positive_float,
                        default=analysis.DEFAULT_ONSET_THRESHOLD, help='onset threshold [rad]')
    parser.add_argument('--link-length', type=positive_float, default=1.0,
                        help='link length of the recorded body (for the power)')


def register(commands):
    analyze = commands.add_parser('analyze', help='metrics of recorded bags')
    analyze.add_argument('bags', nargs='+', metavar='BAG')
    analyze.add_argument('--json', help='write the metrics to this file')
    add_analysis_options(analyze)
    analyze.set_defaults(handler=cmd_analyze)

    plot = commands.add_parser('plot', help='Fig. 2 and Fig. 3 from recorded bags')
    plot.add_argument('bags', nargs='+', metavar='BAG')
    plot.add_argument('--out', required=True, help='output directory')
    plot.add_argument('--format', choices=('png', 'svg', 'pdf'), default='png')
    plot.set_defaults(handler=cmd_plot)
