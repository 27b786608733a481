"""Publish link_forces commands as fast as rclpy allows, for a given time, from its own process.

    python flooder.py KIND SECONDS [DOMAIN_ID]

KIND is malformed (wrong length, NaN, oversized, empty), out_of_range (beyond max_force) or
valid.  Prints ``flooding`` when the first command goes out and ``sent N in S s`` at the end.
"""

import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

COMMANDS = {
    'malformed': [[1.0] * 9, [math.nan] * 10, [1.0] * 10000, []],
    'out_of_range': [[1e308] * 10, [1.0] * 9 + [-1e6]],
    'valid': [[1.1] * 10],
}


def main(kind, seconds):
    rclpy.init()
    node = Node('flooder')
    publisher = node.create_publisher(Float64MultiArray, 'link_forces',
                                      QoSProfile(depth=10,
                                                 reliability=ReliabilityPolicy.RELIABLE))
    while publisher.get_subscription_count() == 0:
        time.sleep(0.01)
    messages = [Float64MultiArray(data=data) for data in COMMANDS[kind]]
    print('flooding', flush=True)
    start = time.monotonic()
    sent = 0
    while time.monotonic() - start < seconds:
        try:
            publisher.publish(messages[sent % len(messages)])
        except Exception:  # a reliable writer whose reader cannot keep up refuses
            pass
        sent += 1
    elapsed = time.monotonic() - start
    print(f'sent {sent} in {elapsed:.3f} s', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(sys.argv[1], float(sys.argv[2]))
