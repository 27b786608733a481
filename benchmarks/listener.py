"""A listener of every topic sim_node publishes, in its own process: counts arrivals.

    python listener.py SECONDS_OF_QUIET

Subscribes (serialized, as a recorder does) joint_states, head_pose, head_twist,
applied_forces, body_markers, /clock and robot_description, prints ``listening`` once
subscribed, and after the first state, once nothing has arrived for SECONDS_OF_QUIET, prints
one JSON line: per topic the count, and of joint_states the first and last arrival on the
monotonic clock and its first 200 arrivals (``early``).  rclpy's events executor takes the
messages: its callbacks cost a few microseconds, so that the listener keeps up with the
fastest sim_node.
"""

import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

TOPICS = {'joint_states': JointState, 'head_pose': PoseStamped, 'head_twist': TwistStamped,
          'applied_forces': JointState, 'body_markers': MarkerArray, '/clock': Clock,
          'robot_description': String}


def main(quiet_s):
    try:
        from rclpy.experimental import EventsExecutor
        executor_class = EventsExecutor
    except ImportError:  # Humble
        from rclpy.executors import SingleThreadedExecutor as executor_class
    rclpy.init()
    node = rclpy.create_node('listener')
    counts = {topic: 0 for topic in TOPICS}
    arrivals = []
    last = [time.monotonic()]

    def counter(topic):
        def on_message(_):
            counts[topic] += 1
            now = time.monotonic()
            last[0] = now
            if topic == 'joint_states':
                arrivals.append(now)
        return on_message

    for topic, message_type in TOPICS.items():
        durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic == 'robot_description'
                      else DurabilityPolicy.VOLATILE)
        node.create_subscription(message_type, topic, counter(topic), QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=durability),
            raw=True)
    executor = executor_class()
    executor.add_node(node)
    print('listening', flush=True)
    while not arrivals or time.monotonic() - last[0] < quiet_s:
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps({'counts': counts, 'first': arrivals[0], 'last': arrivals[-1],
                      'early': arrivals[:200]}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(float(sys.argv[1]))
