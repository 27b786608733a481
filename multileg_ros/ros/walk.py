"""walk: sim_node and gait_node in one process, on one executor, over their real topics.

Both nodes keep their names, parameters and topics; only the process is shared, which takes
the round trip between two processes out of a lock-step run.  Configure them with one
parameters file holding a ``sim_node`` and a ``gait_node`` section::

    walk --ros-args --params-file walk.yaml

The process ends when sim_node reaches its ``duration``, on Ctrl-C or on SIGTERM.
"""

from multileg_ros.ros.gait_node import GaitNode
from multileg_ros.ros.node_main import run_nodes
from multileg_ros.ros.sim_node import SimNode


def main(args=None):
    return run_nodes((SimNode, GaitNode), args, until=lambda nodes: nodes[0].finished)


if __name__ == '__main__':
    raise SystemExit(main())
