"""``multileg interfaces build``: the ROS interface packages that no wheel provides, built from
this checkout's definitions into the active environment.

The package's nodes use ``tf2_msgs/msg/TFMessage`` and a subset of ``simulation_interfaces``.
On a ROS 2 install both come from the distribution; in a virtual environment of the ROS wheels
they are built here: ``interfaces/<package>`` holds the definitions (written from the published
field lists), built with the wheels' ``rosidl_default_generators`` and ``ament_cmake`` by
cmake and a C and C++ compiler, and installed into the environment's prefix.  The wheels'
CMake targets name the Python and numpy headers of the machine that built them; the build maps
them to this environment's (``interfaces/map_wheel_paths.cmake``).

A package whose sources are unchanged since its last build here is not built again; a package
that the distribution already provides is left alone.
"""

import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

from multileg_ros.cli.common import Parser, UsageError

PACKAGES = ('tf2_msgs', 'simulation_interfaces')
SOURCES = Path(__file__).resolve().parents[2] / 'interfaces'
# The file beside an installed package that names the sources it was built from.
STAMP = 'multileg_ros_sources.sha256'
TOOLS = {'cmake': 'cmake (apt install cmake, or pip install cmake)',
         'make': 'make (apt install make)',
         'cc': 'a C compiler (apt install build-essential)',
         'c++': 'a C++ compiler (apt install build-essential)'}


def sources_digest(package, sources=SOURCES):
    """SHA-256 of a package's definitions and build files, and of the path mapping."""
    digest = hashlib.sha256()
    root = sources / package
    for path in sorted(p for p in root.rglob('*') if p.is_file()) + [
            sources / 'map_wheel_paths.cmake']:
        digest.update(str(path.relative_to(sources)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def missing_tools(environ=None):
    """The build tools not found on ``PATH``, each with how to install it."""
    path = (environ or os.environ).get('PATH')
    missing = []
    for tool, hint in TOOLS.items():
        names = {'cc': ('cc', 'gcc', 'clang'), 'c++': ('c++', 'g++', 'clang++')}.get(
            tool, (tool,))
        if not any(shutil.which(name, path=path) for name in names):
            missing.append(hint)
    return missing


def provider(package, prefix):
    """The prefix of another installation (a ROS distribution) that has ``package``, else
    ``None``: what the ament index of ``AMENT_PREFIX_PATH`` finds outside ``prefix``, other
    than a build of these definitions."""
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if not entry or Path(entry).resolve() == prefix.resolve():
            continue
        marker = Path(entry) / 'share' / 'ament_index' / 'resource_index' / 'packages'
        if (marker / package).is_file() and not (Path(entry) / 'share' / package
                                                 / STAMP).is_file():
            return entry
    return None


def build_environment(prefix):
    """The environment of the build: the prefix and this environment (where the wheels are)
    first on ``AMENT_PREFIX_PATH``, ``CMAKE_PREFIX_PATH`` and ``PATH``."""
    env = dict(os.environ)
    prefixes = list(dict.fromkeys((str(prefix), sys.prefix)))
    for name, values in (('AMENT_PREFIX_PATH', prefixes), ('CMAKE_PREFIX_PATH', prefixes),
                         ('PATH', [str(Path(p) / 'bin') for p in prefixes])):
        env[name] = os.pathsep.join(filter(None, (*values, env.get(name))))
    return env


def first_error(done):
    """The line of a failed step's output that says first what went wrong."""
    lines = [line.strip() for line in (done.stderr + done.stdout).splitlines() if line.strip()]
    return next((line for line in lines if 'Error' in line or 'error:' in line),
                lines[-1] if lines else f'exit status {done.returncode}')


def build_package(package, prefix, sources=SOURCES, log=None):
    """Configure, build and install one package into ``prefix``; raises ``UsageError`` naming
    the step that failed (the prefix is written to only once the build has succeeded)."""
    import numpy
    import sysconfig
    env = build_environment(prefix)
    with tempfile.TemporaryDirectory(prefix=f'multileg_{package}_') as build:
        steps = (
            ('configure', ['cmake', '-S', str(sources / package), '-B', build,
                           f'-DCMAKE_INSTALL_PREFIX={prefix}', '-DBUILD_TESTING=OFF',
                           f'-DPython3_EXECUTABLE={sys.executable}',
                           f'-DCMAKE_PROJECT_INCLUDE={sources / "map_wheel_paths.cmake"}',
                           f'-DMULTILEG_PYTHON_INCLUDE={sysconfig.get_paths()["include"]}',
                           f'-DMULTILEG_NUMPY_INCLUDE={numpy.get_include()}']),
            ('build', ['cmake', '--build', build, '-j', str(os.cpu_count() or 1)]),
            ('install', ['cmake', '--install', build]))
        for step, command in steps:
            done = subprocess.run(command, env=env, capture_output=True, text=True)
            if log is not None:
                log.write(f'$ {" ".join(command)}\n{done.stdout}{done.stderr}')
            if done.returncode != 0:
                raise UsageError(f'{package}: cmake {step} failed ({first_error(done)}); '
                                 f'see {log.name if log is not None else "the output"}')


def cmd_interfaces_build(args):
    prefix = Path(args.prefix or sys.prefix).resolve()
    if not (SOURCES / PACKAGES[0]).is_dir():
        raise UsageError(f'no interface definitions at {SOURCES}: multileg interfaces build '
                         'needs a source checkout of multileg_ros')
    unknown = [package for package in args.packages if package not in PACKAGES]
    if unknown:
        raise UsageError(f'unknown interface package {unknown[0]!r} '
                         f'(choose from {", ".join(PACKAGES)})')
    missing = missing_tools()
    if missing:
        raise UsageError('cannot build the interface packages: missing ' + '; '.join(missing))
    log_path = prefix / 'share' / 'multileg_ros_interfaces.log'
    for package in args.packages or PACKAGES:
        elsewhere = provider(package, prefix)
        if elsewhere is not None:
            print(f'{package}: provided by {elsewhere}, not built')
            continue
        stamp = prefix / 'share' / package / STAMP
        digest = sources_digest(package)
        if stamp.is_file() and stamp.read_text().strip() == digest:
            print(f'{package}: up to date in {prefix}')
            continue
        started = time.monotonic()
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, 'a') as log:
            build_package(package, prefix, log=log)
        stamp.write_text(digest + '\n')
        print(f'{package}: built and installed into {prefix} in '
              f'{time.monotonic() - started:.0f} s', flush=True)
    return 0


def register(commands):
    interfaces = commands.add_parser(
        'interfaces', help='the ROS interface packages no wheel provides (tf2_msgs, '
                           'simulation_interfaces), built into this environment')
    verbs = interfaces.add_subparsers(dest='verb', required=True, parser_class=Parser)
    build = verbs.add_parser('build', help='build and install them (idempotent)')
    build.add_argument('packages', nargs='*', metavar='PACKAGE',
                       help=f'the packages to build (default: all, {", ".join(PACKAGES)})')
    build.add_argument('--prefix', help='install prefix (default: this environment, '
                                        f'{sys.prefix})')
    build.set_defaults(handler=cmd_interfaces_build)
