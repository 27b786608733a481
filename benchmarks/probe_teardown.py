"""Catch a node that does not exit after SIGTERM: rounds of lock-step sim_node and gait_node
in their own processes, SIGTERM to both a random delay after both run; a process still alive
``--grace`` seconds later has every thread's native stack taken (gdb, where installed) and its
Python stack (py-spy, where installed), written next to the round's number, then is killed.
It also counts the processes that the nodes' teardown deadline ended (the line it prints) and
the exit statuses.

    python probe_teardown.py [--rounds 100] [--delay 0.0:1.0] [--grace 5] [--domain 170]

"A bounded exit" in docs/nodes.md quotes its counts: the hang was Fast DDS busy-waiting in
``DomainParticipant::set_listener`` while deleting the participant during a discovery
callback (see multileg_ros.ros.teardown).
"""

import argparse
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from multileg_ros.cli.processes import parameter_arguments, ros_environment
from multileg_ros.ros.node_main import TEARDOWN_CUT_SHORT

BIN = Path(sys.executable).parent
NODES = {'sim_node': {'lock_step': True}, 'gait_node': {'lock_step': True, 'gait': 'direct'}}
# The line each node logs once it runs (before it, a signal finds the default handlers).
RUNNING = {'sim_node': b'simulating N=', 'gait_node': b'gait for'}


def native_stacks(pid):
    """What gdb and py-spy say of the threads of ``pid`` (whichever is installed)."""
    report = [f'utime, stime (ticks): {Path(f"/proc/{pid}/stat").read_text().split()[13:15]}']
    for command in (['gdb', '-p', str(pid), '-batch', '-ex', 'thread apply all bt 30'],
                    ['py-spy', 'dump', '--native', '--pid', str(pid)]):
        if shutil.which(command[0]):
            done = subprocess.run(command, capture_output=True, text=True, timeout=120)
            report.append(done.stdout + done.stderr)
    return '\n'.join(report)


def wait_until_running(logs, timeout=60.0):
    """Block until every node has logged that it runs (its log file holds its line)."""
    deadline = time.monotonic() + timeout
    waiting = set(logs)
    while waiting and time.monotonic() < deadline:
        for name in list(waiting):
            logs[name].seek(0)
            if RUNNING[name] in logs[name].read():
                waiting.discard(name)
        time.sleep(0.02)
    if waiting:
        raise SystemExit(f'{", ".join(sorted(waiting))} did not start within {timeout:g} s')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=100)
    parser.add_argument('--delay', default='0.0:1.0',
                        help='seconds from running to SIGTERM')
    parser.add_argument('--grace', type=float, default=5.0, help='seconds allowed to exit')
    parser.add_argument('--domain', type=int, default=170)
    parser.add_argument('--out', default='.', help='where the stacks of a hung process go')
    args = parser.parse_args()
    low, high = (float(v) for v in args.delay.split(':'))
    env = dict(ros_environment(args.domain), PYTHONFAULTHANDLER='1')
    hung = cut_short = failed = 0
    slowest = 0.0
    for k in range(args.rounds):
        logs = {name: tempfile.TemporaryFile() for name in NODES}
        nodes = {name: subprocess.Popen(
                     [str(BIN / name)] + parameter_arguments(parameters), env=env,
                     stdout=logs[name], stderr=subprocess.STDOUT)
                 for name, parameters in NODES.items()}
        wait_until_running(logs)
        time.sleep(random.uniform(low, high))
        stopped = time.monotonic()
        for process in nodes.values():
            process.send_signal(signal.SIGTERM)
        deadline = stopped + args.grace
        for name, process in nodes.items():
            try:
                status = process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                hung += 1
                path = Path(args.out) / f'teardown_{k}_{name}.txt'
                path.write_text(native_stacks(process.pid))
                print(f'round {k}: {name} still running {args.grace:g} s after SIGTERM; '
                      f'stacks in {path}', flush=True)
                process.kill()
                process.wait()
                continue
            slowest = max(slowest, time.monotonic() - stopped)
            logs[name].seek(0)
            log = logs[name].read().decode(errors='replace')
            failed += status != 0
            if TEARDOWN_CUT_SHORT in log:
                cut_short += 1
                print(f'round {k}: {name} exited {status} by the teardown deadline', flush=True)
        for log_file in logs.values():
            log_file.close()
    print(f'{args.rounds} rounds: {hung} process(es) still running after {args.grace:g} s, '
          f'{cut_short} ended by the teardown deadline, {failed} with a non-zero status; '
          f'the slowest exit came {slowest:.2f} s after SIGTERM')


if __name__ == '__main__':
    main()
