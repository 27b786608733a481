"""Place a delivery pause: rounds of sim_node (and gait_node) with a listener that records,
for every message of each state topic, when Python took it, when the middleware received it
and when sim_node wrote it.

    python probe_pause.py [--rounds 40] [--window 6] [--no-gait] [--domain 120]

A round starts sim_node and, unless --no-gait, gait_node (direct wave) in their own
processes, counts from the first applied force (or the first state) for ``window`` seconds,
then interrupts both.  Each round prints one JSON line; a gap of joint_states over 0.1 s is
placed in time (from sim_node's start) with the delays of the first messages after it:
``received - source`` large means the wait was inside DDS, ``taken - received`` large means
the listener's process was late.  "A known pause" in docs/nodes.md quotes its rounds.
"""

import argparse
import json
from pathlib import Path
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import JointState

from multileg_ros.cli.processes import ros_environment

BIN = Path(sys.executable).parent
TOPICS = {'joint_states': JointState, 'head_pose': PoseStamped, 'head_twist': TwistStamped,
          'applied_forces': JointState}
LONG_GAP_NS = 100_000_000


def run_round(domain_id, window_s, with_gait):
    env = ros_environment(domain_id)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node('pause_probe', context=context)
    records = {topic: [] for topic in TOPICS}
    forced = []

    def recorder(topic):
        def take(msg, info):
            records[topic].append((time.time_ns(), info['received_timestamp'],
                                   info['source_timestamp'], time.monotonic_ns()))
            if topic == 'applied_forces' and any(msg.effort):
                forced.append(True)
        return take

    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for topic, msg_type in TOPICS.items():
        node.create_subscription(msg_type, topic, recorder(topic), qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    processes = [subprocess.Popen([str(BIN / 'sim_node')], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)]
    sim_started = time.monotonic_ns()
    if with_gait:
        processes.append(subprocess.Popen([str(BIN / 'gait_node'), '--ros-args', '-p',
                                           'gait:=direct'], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    deadline = time.monotonic() + 60.0
    while not (forced if with_gait else records['joint_states']):
        if time.monotonic() > deadline:
            raise SystemExit('probe_pause: no state within 60 s')
        executor.spin_once(timeout_sec=0.02)
    start = time.monotonic_ns()
    while time.monotonic_ns() < start + window_s * 1e9:
        executor.spin_once(timeout_sec=0.02)
    for process in processes:
        process.send_signal(signal.SIGINT)
    for process in processes:
        process.wait(15.0)
    executor.shutdown()
    node.destroy_node()
    context.try_shutdown()
    states = [record for record in records['joint_states'] if record[3] >= start]
    gaps = []
    for first_after, (before, after) in enumerate(zip(states[:-1], states[1:]), start=1):
        if after[3] - before[3] > LONG_GAP_NS:
            gaps.append({
                'at_s_from_sim_start': round((before[3] - sim_started) / 1e9, 3),
                'length_s': round((after[3] - before[3]) / 1e9, 3),
                'received_minus_source_ms': [round((r[1] - r[2]) / 1e6, 1)
                                             for r in states[first_after:first_after + 3]],
                'taken_minus_received_ms': [round((r[0] - r[1]) / 1e6, 1)
                                            for r in states[first_after:first_after + 3]],
                'other_topics_in_gap': {topic: sum(before[3] < r[3] < after[3] for r in rs)
                                        for topic, rs in records.items()
                                        if topic != 'joint_states'},
            })
    return {'states': len(states), 'gaps': gaps}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=40)
    parser.add_argument('--window', type=float, default=6.0, help='seconds counted a round')
    parser.add_argument('--no-gait', action='store_true', help='sim_node alone')
    parser.add_argument('--domain', type=int, default=120,
                        help='first ROS_DOMAIN_ID; rounds cycle through 20 from it')
    args = parser.parse_args()
    paused = 0
    for k in range(args.rounds):
        result = run_round(args.domain + k % 20, args.window, not args.no_gait)
        paused += bool(result['gaps'])
        print(json.dumps({'round': k, **result}), flush=True)
    print(f'{paused} of {args.rounds} rounds with a joint_states gap over '
          f'{LONG_GAP_NS / 1e9:g} s')


if __name__ == '__main__':
    main()
