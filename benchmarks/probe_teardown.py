"""Catch a node that does not exit after SIGTERM: rounds of lock-step sim_node and gait_node
in their own processes, SIGTERM to both after a random delay; a process still alive
``--grace`` seconds later has every thread's native stack taken (gdb, where installed) and its
Python stack (py-spy, where installed), written next to the round's number, then is killed.

    python probe_teardown.py [--rounds 100] [--delay 1.0:2.0] [--grace 5] [--domain 170]

The README's issue notes quote its counts (a teardown hang in rclpy's ``Node.destroy_node``).
"""

import argparse
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time

from multileg_ros.cli.processes import parameter_arguments, ros_environment

BIN = Path(sys.executable).parent


def native_stacks(pid):
    """What gdb and py-spy say of the threads of ``pid`` (whichever is installed)."""
    report = [f'utime, stime (ticks): {Path(f"/proc/{pid}/stat").read_text().split()[13:15]}']
    for command in (['gdb', '-p', str(pid), '-batch', '-ex', 'thread apply all bt 30'],
                    ['py-spy', 'dump', '--native', '--pid', str(pid)]):
        if shutil.which(command[0]):
            done = subprocess.run(command, capture_output=True, text=True, timeout=120)
            report.append(done.stdout + done.stderr)
    return '\n'.join(report)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=100)
    parser.add_argument('--delay', default='1.0:2.0', help='seconds from start to SIGTERM')
    parser.add_argument('--grace', type=float, default=5.0, help='seconds allowed to exit')
    parser.add_argument('--domain', type=int, default=170)
    parser.add_argument('--out', default='.', help='where the stacks of a hung process go')
    args = parser.parse_args()
    low, high = (float(v) for v in args.delay.split(':'))
    env = dict(ros_environment(args.domain), PYTHONFAULTHANDLER='1')
    hung = 0
    for k in range(args.rounds):
        nodes = {name: subprocess.Popen(
                     [str(BIN / name)] + parameter_arguments(parameters), env=env,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for name, parameters in (('sim_node', {'lock_step': True}),
                                          ('gait_node', {'lock_step': True, 'gait': 'direct'}))}
        time.sleep(random.uniform(low, high))
        for process in nodes.values():
            process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + args.grace
        for name, process in nodes.items():
            try:
                process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                hung += 1
                path = Path(args.out) / f'teardown_{k}_{name}.txt'
                path.write_text(native_stacks(process.pid))
                print(f'round {k}: {name} still running {args.grace:g} s after SIGTERM; '
                      f'stacks in {path}', flush=True)
                process.kill()
                process.wait()
    print(f'{hung} process(es) hung in {args.rounds} rounds')


if __name__ == '__main__':
    main()
