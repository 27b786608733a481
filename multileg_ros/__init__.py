"""Springy multi-link body of multi-legged walkers: simulation core, ROS 2 nodes, analysis.

The core modules (``model``, ``dense``, ``gaits``, ``simulation``, ``analysis``, ``floquet``,
``sweep``, ``bags``) need numpy and scipy only; the nodes (``sim_node``, ``gait_node``,
``bag_recorder``) need rclpy.
"""

__version__ = '0.1.0'
