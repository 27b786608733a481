"""The ``multileg`` command line: offline runs, ROS runs, bags, stability and parameter studies."""
