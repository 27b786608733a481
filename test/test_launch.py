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

pytestmark = pytest.mark.quick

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
    assert {node.get('exec') for node in nodes} == {'sim_node', 'gait_node', 'controller_node',
                                                    'bag_recorder'}
    for node in nodes:
        assert node.get('pkg') == 'multileg_ros' and node.get('exec') in scripts


def test_every_named_file_is_installed(launch, setup_arguments):
    installed = installed_share_files(setup_arguments)
    named = [value for element in launch.iter() for value in element.attrib.values()
             if SHARE in value]
    assert len(named) == 4  # the config file of each node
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
    from multileg_ros.ros import bag_recorder, controller_node, gait_node, sim_node
    module = {'sim_node': sim_node, 'gait_node': gait_node, 'bag_recorder': bag_recorder,
              'controller_node': controller_node}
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


def substitute(text, values):
    """``text`` with the launch substitutions this file uses resolved, innermost first:
    ``$(var NAME)``, ``$(find-pkg-share PKG)`` (the source tree) and ``$(eval 'EXPR')``
    (Python, as ros2 launch evaluates it)."""
    while '$(' in text:
        start = text.rindex('$(')
        depth, end = 0, start + 1
        for end in range(start + 1, len(text)):
            depth += {'(': 1, ')': -1}.get(text[end], 0)
            if depth == 0:
                break
        kind, _, argument = text[start + 2:end].partition(' ')
        if kind == 'var':
            value = values[argument]
        elif kind == 'find-pkg-share':
            value = str(REPO)
        elif kind == 'eval':
            value = str(eval(argument.strip().strip("'"), {'__builtins__': {'float': float}}))
        else:
            raise AssertionError(f'substitution $({kind}) is not covered by this test')
        text = text[:start] + value + text[end + 1:]
    return text


def truthy(text):
    return text.strip().lower() in ('true', '1')


def launched_nodes(launch, **arguments):
    """``{executable: {parameter: value}}`` of the nodes the launch file starts with these
    arguments, parameter files first, then the ``<param name= value=>`` that follow."""
    values, nodes = {}, {}
    for element in launch:
        condition, exception = element.get('if'), element.get('unless')
        if condition is not None and not truthy(substitute(condition, values)):
            continue
        if exception is not None and truthy(substitute(exception, values)):
            continue
        if element.tag == 'arg':
            values[element.get('name')] = str(arguments.pop(element.get('name'),
                                                            element.get('default')))
        elif element.tag == 'let':
            values[element.get('name')] = substitute(element.get('value'), values)
        elif element.tag == 'node':
            parameters = {}
            for param in element.findall('param'):
                if param.get('from'):
                    path = Path(substitute(param.get('from'), values))
                    parameters.update(yaml.safe_load(path.read_text())
                                      [element.get('name')]['ros__parameters'])
                else:
                    parameters[param.get('name')] = yaml.safe_load(
                        substitute(param.get('value'), values))
            nodes[element.get('exec')] = parameters
    assert not arguments, f'not arguments of the launch file: {arguments}'
    return nodes


def test_shared_arguments_reach_both_nodes(launch):
    nodes = launched_nodes(launch, gait='retrograde', n_links=20, lock_step='true')
    for name, value in (('n_links', 20), ('lock_step', True)):
        assert nodes['sim_node'][name] == nodes['gait_node'][name] == value
    assert nodes['gait_node']['gait'] == 'retrograde'
    assert 'bag_recorder' not in nodes
    assert set(launched_nodes(launch, record='true')) == {'sim_node', 'gait_node',
                                                          'bag_recorder'}


@pytest.mark.parametrize('controller', ['', 'multileg_ros.example_controllers.head_speed:HeadSpeedPI'],
                         ids=['gait', 'controller'])
def test_every_combination_follows_the_time_rule_of_the_core(launch, controller):
    """The launch file decides lock-step and who follows /clock as
    :func:`multileg_ros.core.time_rule.time_roles` does, for every real-time factor (0, 1 and
    another), lock_step and use_sim_time, with a gait or a controller driving."""
    from multileg_ros.core.time_rule import time_roles
    driver = 'controller_node' if controller else 'gait_node'
    checked = 0
    for real_time_factor in (0.0, 1.0, 5.0, 0.5):
        for lock_step in ('false', 'true'):
            for use_sim_time in ('false', 'true'):
                nodes = launched_nodes(launch, real_time_factor=real_time_factor,
                                       lock_step=lock_step, use_sim_time=use_sim_time,
                                       record='true', controller=controller)
                roles = time_roles(real_time_factor, truthy(lock_step), truthy(use_sim_time))
                sim = nodes['sim_node']
                case = (real_time_factor, lock_step, use_sim_time)
                assert sim['lock_step'] is nodes[driver]['lock_step'] is roles.lock_step, case
                assert sim['use_sim_time'] is roles.sim_follows_clock, case
                assert nodes[driver]['use_sim_time'] is roles.driver_follows_clock, case
                assert nodes['bag_recorder']['use_sim_time'] is roles.others_follow_clock, case
                # sim_node's own reading of its parameters publishes /clock where the rule
                # says it does.
                assert time_roles(sim['real_time_factor'], sim['lock_step'],
                                  publish_clock=sim['publish_clock'],
                                  driven=False).sim_publishes_clock \
                    is roles.sim_publishes_clock, case
                checked += 1
    assert checked == 16


def test_a_controller_runs_in_place_of_the_gait(launch):
    spec = 'multileg_ros.example_controllers.head_speed:HeadSpeedPI'
    nodes = launched_nodes(launch, controller=spec, lock_step='true', record='true')
    assert set(nodes) == {'sim_node', 'controller_node', 'bag_recorder'}
    controller = nodes['controller_node']
    assert controller['controller'] == spec
    assert controller['lock_step'] is nodes['sim_node']['lock_step'] is True
    # In lock-step the controller answers each tick at the tick's time (the time rule).
    assert controller['use_sim_time'] is False
    assert 'controller_node' not in launched_nodes(launch)


def test_glob_of_setup_finds_the_launch_file():
    assert glob(str(REPO / 'launch' / '*.launch.xml')) == [str(LAUNCH)]
