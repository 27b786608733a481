"""The listener of test_rounds, in a process of its own so that it can run under another
middleware configuration than the test process.

    python round_listener.py WINDOW_S AFTER_S

Waits (up to 60 s) until the gait's forces are applied and states arrive, then records the
arrival of every joint_states for WINDOW_S seconds and AFTER_S more, and prints one JSON
line: ``{"arrivals": [...], "start": t0, "end": t1}`` on the monotonic clock (shared by the
processes of the machine).
"""

import gc
import json
import os
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def spin_for(executor, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))


def main(window_s, after_s):
    rclpy.init(domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('round_listener')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    arrivals, forced = [], []
    node.create_subscription(JointState, 'joint_states',
                             lambda _: arrivals.append(time.monotonic()), qos)
    node.create_subscription(JointState, 'applied_forces',
                             lambda msg: forced.append(any(abs(f) > 0.0 for f in msg.effort)),
                             qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while not (any(forced) and arrivals):
        if time.monotonic() > deadline:
            raise SystemExit('round_listener: the gait did not drive the body within 60 s')
        executor.spin_once(timeout_sec=0.01)
    # A full collection in the listener would look like a gap of the node's.
    gc.collect()
    gc.disable()
    start = time.monotonic()
    spin_for(executor, window_s)
    end = time.monotonic()
    spin_for(executor, after_s)
    gc.enable()
    print(json.dumps({'arrivals': [t for t in arrivals if t >= start], 'start': start,
                      'end': end}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(float(sys.argv[1]), float(sys.argv[2]))
