"""The RIHS01 type hashes of the released interface packages, computed by rosidl's own tools:
each released package is built as it is released, by this environment's rosidl generators
(the wheels of one distribution), into a scratch prefix, and the hashes of the types this
project defines are read from the type descriptions the build writes.

    python interfaces/record_hashes.py DISTRIBUTION RELEASED_PACKAGE_DIR ...

A released package directory is the package's folder of an upstream checkout at a release
(tf2_msgs of ros2/geometry2, simulation_interfaces of ros-simulation/simulation_interfaces).
Prints the ``DISTRIBUTION`` entry of interfaces/type_hashes.json.
"""

import json
from pathlib import Path
import shutil
import sys
import tempfile

from multileg_ros.cli.interfaces import build_package, SOURCES

HERE = Path(__file__).resolve().parent


def defined_types(package):
    """``package/kind/Type`` of every definition of ours in ``package``."""
    root = SOURCES / package
    return sorted(f'{package}/{path.parent.name}/{path.stem}'
                  for path in root.glob('*/*') if path.suffix in ('.msg', '.srv', '.action'))


def released_hashes(released_dirs):
    hashes = {}
    with tempfile.TemporaryDirectory(prefix='multileg_released_') as scratch:
        sources, prefix = Path(scratch) / 'sources', Path(scratch) / 'prefix'
        sources.mkdir()
        shutil.copy(HERE / 'map_wheel_paths.cmake', sources)
        for released in map(Path, released_dirs):
            package = released.name
            shutil.copytree(released, sources / package)
            with open(Path(scratch) / 'build.log', 'a') as log:
                build_package(package, prefix, sources, log)
            for type_name in defined_types(package):
                _, kind, name = type_name.split('/')
                description = json.loads(
                    (prefix / 'share' / package / kind / f'{name}.json').read_text())
                hashes[type_name] = next(entry['hash_string']
                                         for entry in description['type_hashes']
                                         if entry['type_name'] == type_name)
    return hashes


if __name__ == '__main__':
    distribution, *released = sys.argv[1:]
    print(json.dumps({distribution: released_hashes(released)}, indent=1, sort_keys=True))
