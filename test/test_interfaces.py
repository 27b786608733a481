"""The interface packages no wheel provides: built from the project's definitions by
``multileg interfaces build``, on the wire the released packages' types (their RIHS01 type
hashes, recorded in interfaces/type_hashes.json by interfaces/record_hashes.py)."""

import json
import os
from pathlib import Path
import sys

import pytest

from helpers import multileg
from multileg_ros.cli.interfaces import missing_tools, PACKAGES, sources_digest, STAMP
from multileg_ros.ros.distributions import running_distribution

REPO = Path(__file__).resolve().parent.parent
RECORDED = json.loads((REPO / 'interfaces' / 'type_hashes.json').read_text())
DISTRIBUTION = running_distribution()
RECORDED_HERE = RECORDED.get(DISTRIBUTION, {})


def share_directory(package):
    """``package``'s share directory: in the first prefix of ``AMENT_PREFIX_PATH`` whose
    ament index has it, else (a virtual environment of the wheels) this environment's."""
    prefixes = [*filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)),
                sys.prefix]
    for prefix in map(Path, prefixes):
        if (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
                / package).is_file():
            return prefix / 'share' / package
    pytest.fail(f'{package} is not installed: run multileg interfaces build')


def built_hash(type_name):
    """The RIHS01 hash that the installed package's type description gives ``type_name``."""
    package, kind, name = type_name.split('/')
    description = json.loads((share_directory(package) / kind / f'{name}.json').read_text())
    return next(entry['hash_string'] for entry in description['type_hashes']
                if entry['type_name'] == type_name)


@pytest.mark.quick
def test_every_definition_has_a_recorded_hash_on_each_distribution():
    defined = sorted(f'{package}/{path.parent.name}/{path.stem}'
                     for package in PACKAGES
                     for path in (REPO / 'interfaces' / package).glob('*/*')
                     if path.suffix in ('.msg', '.srv', '.action'))
    assert {'jazzy', 'kilted'} <= set(RECORDED)
    for distribution, hashes in RECORDED.items():
        assert sorted(hashes) == defined, distribution


@pytest.mark.quick
@pytest.mark.parametrize('package', PACKAGES)
def test_installed_package_is_built_from_these_definitions(package):
    stamp = share_directory(package) / STAMP
    if not stamp.is_file():
        pytest.skip(f'{package} comes from the ROS distribution, not from these definitions')
    assert stamp.read_text().strip() == sources_digest(package), (
        f'{package} was built from other definitions: run multileg interfaces build')


@pytest.mark.quick
@pytest.mark.parametrize('type_name', sorted(RECORDED_HERE) or [
    pytest.param(None, marks=pytest.mark.skip(reason=f'no hashes recorded for {DISTRIBUTION}'))])
def test_type_hash_equals_the_released_package(type_name):
    assert built_hash(type_name) == RECORDED_HERE[type_name]


@pytest.mark.nodes
@pytest.mark.parametrize('type_name', ['tf2_msgs/msg/TFMessage',
                                       'simulation_interfaces/msg/EntityState'])
def test_wire_type_hash_is_the_released_one(participant, type_name):
    """What a publisher announces to the graph, the hash its peers match on."""
    import importlib
    if type_name not in RECORDED_HERE:
        pytest.skip(f'no hashes recorded for {DISTRIBUTION}')
    package, kind, name = type_name.split('/')
    message_type = getattr(importlib.import_module(f'{package}.{kind}'), name)
    topic = f'/hash_{name.lower()}'
    participant.node.create_publisher(message_type, topic, 1)
    endpoints = participant.node.get_publishers_info_by_topic(topic)
    assert len(endpoints) == 1
    assert endpoints[0].topic_type == type_name
    assert str(endpoints[0].topic_type_hash) == RECORDED_HERE[type_name]


def tool_directory(directory, tools):
    """A directory of executables named ``tools`` (each does nothing)."""
    directory.mkdir()
    for tool in tools:
        path = directory / tool
        path.write_text('#!/bin/sh\nexit 0\n')
        path.chmod(0o755)
    return directory


@pytest.mark.quick
def test_missing_tools_are_each_named_with_how_to_install_them(tmp_path):
    only_make = tool_directory(tmp_path / 'bin', ['make', 'gcc', 'g++'])
    assert missing_tools({'PATH': str(only_make)}) == [
        'cmake (apt install cmake, or pip install cmake)']
    complete = tool_directory(tmp_path / 'all', ['cmake', 'make', 'cc', 'c++'])
    assert missing_tools({'PATH': str(complete)}) == []


@pytest.mark.quick
def test_build_without_cmake_fails_in_one_line_and_changes_nothing(tmp_path):
    prefix = tmp_path / 'prefix'
    without_cmake = tool_directory(tmp_path / 'bin', ['make', 'cc', 'c++'])
    env = dict(os.environ, PATH=str(without_cmake))
    import subprocess
    done = subprocess.run([str(Path(sys.executable).parent / 'multileg'), 'interfaces',
                           'build', '--prefix', str(prefix)], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2
    assert done.stdout == ''
    assert done.stderr.splitlines() == [
        'multileg: error: cannot build the interface packages: missing cmake '
        '(apt install cmake, or pip install cmake)']
    assert not prefix.exists()


@pytest.mark.quick
def test_unknown_package_is_refused(tmp_path):
    done = multileg('interfaces', 'build', 'geometry_msgs', '--prefix', tmp_path / 'prefix')
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "multileg: error: unknown interface package 'geometry_msgs' "
        '(choose from tf2_msgs, simulation_interfaces)']
    assert not (tmp_path / 'prefix').exists()


@pytest.mark.slow
def test_build_into_a_fresh_prefix_then_again_is_idempotent(tmp_path):
    prefix = tmp_path / 'prefix'
    first = multileg('interfaces', 'build', 'tf2_msgs', '--prefix', prefix)
    assert first.returncode == 0, first.stderr
    assert first.stdout.startswith(f'tf2_msgs: built and installed into {prefix} in ')
    assert len(first.stdout.splitlines()) == 1
    description = json.loads(
        (prefix / 'share' / 'tf2_msgs' / 'msg' / 'TFMessage.json').read_text())
    assert description['type_hashes'][0]['hash_string'] == RECORDED[DISTRIBUTION][
        'tf2_msgs/msg/TFMessage']
    again = multileg('interfaces', 'build', 'tf2_msgs', '--prefix', prefix)
    assert again.returncode == 0, again.stderr
    assert again.stdout.splitlines() == [f'tf2_msgs: up to date in {prefix}']
