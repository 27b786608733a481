"""``multileg demo``: the three gaits recorded from ROS nodes in lock-step, and the paper
reproduced from the bags."""

from concurrent.futures import ThreadPoolExecutor
import os
import subprocess
import sys
import threading
import time

from multileg_ros.cli import processes
from multileg_ros.cli.analyze import add_analysis_options, metrics_of_bags, save_run_figures
from multileg_ros.cli.common import (add_perturbation_argument, DOMAIN_ID, positive_float,
                                     prepare_out_dir, print_metrics_table, report_claims, SEED,
                                     UsageError, whole_number, write_json)
from multileg_ros.cli.pictures import save_demo_pictures
from multileg_ros.cli.run import sim_and_gait
from multileg_ros.core import gaits
from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.time_rule import time_roles


class _GaitRun:
    """One gait of the demo: recorder, simulator and gait node on their own ROS domain."""

    def __init__(self, gait, out_dir, args, domain_id, interrupted):
        self.gait = gait
        self.interrupted = interrupted
        self.bag = out_dir / gait
        self.args = args
        self.domain_id = domain_id
        self.log_path = out_dir / 'logs' / f'{gait}.log'

    def __call__(self):
        args = self.args
        env = processes.ros_environment(self.domain_id)
        with open(self.log_path, 'w') as log:
            # As fast as possible with a gait: lock-step, the recorder on simulated time.
            recorder = processes.NodeProcess(
                'multileg_ros.ros.bag_recorder',
                {'output': str(self.bag), 'label': self.gait,
                 'use_sim_time': time_roles(0.0).others_follow_clock},
                env=env, stdout=log, stderr=subprocess.STDOUT)
            steps = args.steps_per_command
            nodes = sim_and_gait(
                self.gait, args.t_end, 0.0, True, args.n_links, args.perturbation,
                extra_sim_parameters={'integration_step': DEFAULTS.step,
                                      'steps_per_command': steps,
                                      'publish_rate': 1.0 / (steps * DEFAULTS.step),
                                      'wait_for_subscribers': 1, 'seed': args.seed},
                one_process=args.one_process, env=env, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT)
            sim = nodes[0]
            relay = threading.Thread(target=self._relay, args=(sim, log), daemon=True)
            relay.start()
            nodes.append(recorder)
            first = None
            try:
                first = processes.wait_for_first_exit(nodes, until=self.interrupted.is_set)
            finally:
                statuses = {sim.name: sim.wait() if first is sim else sim.stop()}
                statuses.update({node.name: node.stop() for node in nodes[1:]})
            relay.join(5.0)
        failed = {name: status for name, status in statuses.items() if status != 0}
        if first is None:
            return None
        if first is not sim or failed:
            raise RuntimeError(f'{self.gait}: {first.name} stopped first '
                               f'(exit statuses {statuses}); see {self.log_path}')
        return self.bag

    def _relay(self, sim, log):
        """Copy the simulator's output to the log and show its progress lines."""
        for line in sim.process.stdout:
            text = line.decode(errors='replace')
            log.write(text)
            log.flush()
            if 'progress' in text:
                print(f'{self.gait}: {text.split("]: ", 1)[-1].strip()}', file=sys.stderr,
                      flush=True)


def cmd_demo(args):
    out_dir = prepare_out_dir(args.out)
    existing = [str(out_dir / g) for g in gaits.GAIT_NAMES if (out_dir / g).exists()]
    if existing:
        raise UsageError(f'{", ".join(existing)} exist already; choose another --out')
    (out_dir / 'logs').mkdir(exist_ok=True)
    base_domain = args.domain_id
    if base_domain is None:
        base_domain = int(os.environ.get('ROS_DOMAIN_ID', '0'))
    interrupted = threading.Event()
    jobs = [_GaitRun(gait, out_dir, args, base_domain + (i if args.jobs > 1 else 0),
                     interrupted)
            for i, gait in enumerate(gaits.GAIT_NAMES)]
    started = time.monotonic()
    print(f'recording {len(jobs)} gaits to {out_dir} (t = 0 ... {args.t_end:g}, lock-step, '
          f'{args.jobs} at a time)', file=sys.stderr)
    try:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(job) for job in jobs]
            try:
                bags = [future.result() for future in futures]
            except KeyboardInterrupt:
                # The gaits that run stop their nodes; the others do not start.
                interrupted.set()
                for future in futures:
                    future.cancel()
                raise
    except RuntimeError as error:
        raise UsageError(str(error)) from None
    print(f'recorded in {time.monotonic() - started:.1f} s', file=sys.stderr)
    metrics, runs = metrics_of_bags(bags, args)
    write_json(out_dir / 'metrics.json', metrics)
    save_run_figures(runs, out_dir, args.format)
    drawing = time.monotonic()
    save_demo_pictures(runs, metrics, out_dir, args.format)
    print(f'snapshots and animations drawn in {time.monotonic() - drawing:.1f} s',
          file=sys.stderr)
    print_metrics_table(metrics)
    report_claims(metrics)
    return 0


def register(commands):
    demo = commands.add_parser('demo', help='record the three gaits from ROS nodes and '
                                            'reproduce the paper from the bags')
    demo.add_argument('--out', required=True, help='output directory')
    demo.add_argument('--t-end', type=positive_float, default=DEFAULTS.t_end)
    add_perturbation_argument(demo, DEFAULTS.command_perturbation)
    demo.add_argument('--seed', type=SEED, default=0)
    demo.add_argument('--n-links', type=whole_number(2), default=10)
    demo.add_argument('--steps-per-command', type=whole_number(1), default=5,
                      help=f'integration steps of {DEFAULTS.step} per gait command')
    demo.add_argument('--one-process', action='store_true',
                      help='sim_node and gait_node of each gait in one process (walk)')
    demo.add_argument('--jobs', type=int, choices=(1, 2, 3), default=2,
                      help='gaits recorded at once, each on its own ROS domain')
    demo.add_argument('--domain-id', type=DOMAIN_ID, default=None,
                      help='first ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)')
    demo.add_argument('--format', choices=('png', 'svg', 'pdf'), default='png')
    add_analysis_options(demo)
    demo.set_defaults(handler=cmd_demo)
