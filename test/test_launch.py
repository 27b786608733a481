"""walk.launch.xml, checked without ros2 launch (not on these registries): it parses, names
only installed executables and files, declares every argument it uses, and sets only
parameters the nodes declare."""

from glob import glob
import os
from pathlib import Path
import re
import runpy
from unittest import mock
from xml.etree import ElementTree

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
LAUNCH = REPO / 'launch' / 'walk.launch.xml'
SHARE = '$(find-pkg-share multileg_ros)/'


@pytest.fixture(scope='module')
def setup_arguments():
    """The keyword arguments setup.py hands to setuptools."""
    with mock.patch('setuptools.setup') as setup:
        cwd = os.getcwd()
        os.chdir(REPO)
        try:
            runpy.run_path(str(REPO / 'setup.py'))
        finally:
            os.chdir(cwd)
    return setup.call_args.kwargs


@pytest.fixture(scope='module')
def launch():
    return ElementTree.parse(LAUNCH).getroot()


def installed_share_files(setup_arguments):
    """Paths below share/multileg_ros that the data_files install."""
    files = set()
    for target, sources in setup_arguments['data_files']:
        if target.startswith('share/multileg_ros'):
            below = target[len('share/multileg_ros'):].strip('/')
            files.update(str(Path(below) / Path(source).name) for source in sources)
    return files


def test_launch_file_is_installed(setup_arguments):
    assert 'launch/walk.launch.xml' in installed_share_files(setup_arguments)


def test_every_exec_is_a_console_script(launch, setup_arguments):
    scripts = {entry.split('=')[0].strip()
               for entry in setup_arguments['entry_points']['console_scripts']}
    nodes = launch.findall('.//node')
    assert {node.get('exec') for node in nodes} == {'sim_node', 'gait_node', 'bag_recorder'}
    for node in nodes:
        assert node.get('pkg') == 'multileg_ros' and node.get('exec') in scripts


def test_every_named_file_is_installed(launch, setup_arguments):
    installed = installed_share_files(setup_arguments)
    named = [value for element in launch.iter() for value in element.attrib.values()
             if SHARE in value]
    assert len(named) == 3
    for value in named:
        relative = value.split(SHARE, 1)[1]
        assert relative in installed, relative
        assert (REPO / relative).is_file()


def test_every_argument_used_is_declared_before(launch):
    declared = set()
    for element in launch.iter():
        for value in element.attrib.values():
            for name in re.findall(r'\$\(var ([\w]+)\)', value):
                assert name in declared, f'$(var {name}) used before it is declared'
        if element.tag in ('arg', 'let'):
            declared.add(element.get('name'))
    assert {'gait', 'n_links', 'real_time_factor', 'lock_step', 'use_sim_time',
            'record'} <= declared


def node_parameters(exec_name):
    from multileg_ros.ros import bag_recorder, gait_node, sim_node
    module = {'sim_node': sim_node, 'gait_node': gait_node, 'bag_recorder': bag_recorder}
    return {spec.name for spec in module[exec_name].PARAMETERS} | {'use_sim_time'}


def test_every_parameter_is_declared_by_its_node(launch):
    for node in launch.findall('.//node'):
        declared = node_parameters(node.get('exec'))
        for param in node.findall('param'):
            if param.get('from'):
                path = REPO / param.get('from').split(SHARE, 1)[1]
                section = yaml.safe_load(path.read_text())[node.get('name')]
                assert set(section['ros__parameters']) <= declared
            else:
                assert param.get('name') in declared, (node.get('exec'), param.get('name'))


def test_shared_arguments_reach_both_nodes(launch):
    passed = {node.get('exec'): {p.get('name'): p.get('value') for p in node.findall('param')
                                 if p.get('name')}
              for node in launch.findall('.//node')}
    for name in ('n_links', 'lock_step', 'use_sim_time'):
        assert passed['sim_node'][name] == passed['gait_node'][name] == f'$(var {name})'
    assert passed['gait_node']['gait'] == '$(var gait)'
    assert '$(var real_time_factor)' in passed['sim_node']['real_time_factor']
    recorder = launch.find(".//node[@exec='bag_recorder']")
    assert recorder.get('if') == '$(var record)'


def test_glob_of_setup_finds_the_launch_file():
    assert glob(str(REPO / 'launch' / '*.launch.xml')) == [str(LAUNCH)]
