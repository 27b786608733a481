import os
import pathlib
import sys

# Tests talk over loopback only, unless the caller chose otherwise.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
sys.path.insert(0, str(pathlib.Path(__file__).parent))
