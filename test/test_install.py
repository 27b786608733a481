"""colcon builds the package into the layout ``ros2 run`` uses."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

from ros_helpers import fresh_domain_id

REPO = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def test_colcon_install_tree_runs(tmp_path):
    source = tmp_path / 'src' / 'multileg_ros'
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', '__pycache__', '*.egg-info', 'results'))
    build = subprocess.run([str(BIN / 'colcon'), '--log-base', 'log', 'build',
                            '--base-paths', 'src'], cwd=tmp_path, capture_output=True,
                           text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = tmp_path / 'install' / 'multileg_ros'
    for executable in ('sim_node', 'gait_node', 'multileg'):
        path = prefix / 'lib' / 'multileg_ros' / executable
        assert path.is_file() and os.access(path, os.X_OK), path
    share = prefix / 'share' / 'multileg_ros'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'sim_node.yaml').is_file()
    assert (share / 'config' / 'gait_node.yaml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'multileg_ros').is_file()

    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site),
               ROS_DOMAIN_ID=str(fresh_domain_id()))
    found = subprocess.run(
        [sys.executable, '-c', 'from multileg_ros.ros import node_parameters as p;'
         'print(p.config_file("sim_node")); print(p.__file__)'],
        cwd=tmp_path, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert found[0] == str(share / 'config' / 'sim_node.yaml')
    assert found[1].startswith(str(site))
    run = subprocess.run([str(prefix / 'lib' / 'multileg_ros' / 'sim_node'), '--ros-args',
                          '-p', 'duration:=0.5', '-p', 'real_time_factor:=0.0'],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert 'reached duration 0.5 s after publishing 51 states' in run.stderr
