"""One vocabulary of model and gait parameters: every command takes ``--set`` with the same
names and aliases, and a named gait's lag is a magnitude that only the gait name signs."""

import pytest

from multileg_ros.cli.common import body_and_gait, UsageError
from multileg_ros.cli.main import build_parser
from multileg_ros.core import gaits
from multileg_ros.core.study_parameters import ALIASES, PARAMETERS, study_point

pytestmark = pytest.mark.quick

COMMANDS_WITH_PARAMETERS = {
    'simulate': ['--gait', 'direct', '--out', 'x'],
    'reproduce': ['--out', 'x'],
    'floquet': ['--gait', 'direct'],
    'sweep': ['--axis', 'period=5,6', '--out', 'x'],
    'critical': ['--gait', 'direct', '--param', 'period'],
    'stability-map': ['--gait', 'direct', '--x', 'period=5:6:2', '--y', 'offset=1:2:2',
                      '--out', 'x'],
    'continuation': ['--gait', 'direct', '--param', 'period=5:6:2', '--out', 'x'],
}


def parse(*argv):
    return build_parser().parse_args(list(argv))


@pytest.mark.parametrize('command', sorted(COMMANDS_WITH_PARAMETERS))
def test_every_command_with_parameters_takes_set_with_every_name_and_alias(command, capsys):
    for name in list(PARAMETERS) + list(ALIASES):
        args = parse(command, *COMMANDS_WITH_PARAMETERS[command], '--set', f'{name}=2')
        assert args.set == [f'{name}=2']
    with pytest.raises(SystemExit):
        parse(command, '--help')
    help_text = ' '.join(capsys.readouterr().out.split())
    for name in PARAMETERS:
        assert name in help_text, (command, name)
    for alias, name in ALIASES.items():
        assert f'{name} ({alias})' in help_text, (command, alias)


@pytest.mark.parametrize('gait_name, magnitude', [('direct', 0.4), ('retrograde', 0.4),
                                                  ('retrograde', -0.4), ('constant', 0.4)])
def test_a_named_gaits_lag_is_a_magnitude_and_set_speaks_the_signed_lag(gait_name, magnitude):
    by_flag = body_and_gait(parse('simulate', '--gait', gait_name, '--out', 'x',
                                  '--phase-lag', str(magnitude)), gait_name)
    signed = {'direct': 0.4, 'retrograde': -0.4, 'constant': 0.0}[gait_name]
    by_set = body_and_gait(parse('simulate', '--gait', gait_name, '--out', 'x',
                                 '--set', f'lag={signed}'), gait_name)
    assert by_flag == by_set
    assert by_flag[1].phase_lag == signed and by_flag[1].name == gait_name
    assert by_flag[1] == gaits.make_gait(gait_name, phase_lag=magnitude)
    assert by_flag == study_point(gait_name, {'phase_lag': signed})


def test_set_overrides_the_flags_and_a_lag_against_the_gait_says_so_in_its_name():
    body, gait = body_and_gait(parse('simulate', '--gait', 'direct', '--out', 'x',
                                     '--spring-stiffness', '3', '--set', 'k=2',
                                     '--set', 'lag=-0.5', '--mass', '2'), 'direct')
    assert body.spring_stiffness == 2.0 and body.mass == 2.0
    assert gait.phase_lag == -0.5 and gait.name == 'lag -0.500'


@pytest.mark.parametrize('settings, message', [
    (['k=1', 'spring_stiffness=2'], 'spring_stiffness is set twice'),
    (['mass=2'], 'mass is read-only'),
    (['k=inf'], 'spring_stiffness must be finite'),
    (['wobble=1'], "unknown parameter 'wobble'"),
])
def test_a_bad_setting_is_one_usage_error_naming_it(settings, message):
    argv = ['simulate', '--gait', 'direct', '--out', 'x']
    for setting in settings:
        argv += ['--set', setting]
    with pytest.raises(UsageError, match=message):
        body_and_gait(parse(*argv), 'direct')


def test_gait_node_builds_its_gait_by_the_same_route():
    from multileg_ros.ros.gait_node import gait_from_values
    values = {'gait': 'retrograde', 'amplitude': 1.5, 'offset': 2.5, 'period': 7.0,
              'phase_lag': 0.3}
    assert gait_from_values(values) == study_point('retrograde', {
        'amplitude': 1.5, 'offset': 2.5, 'period': 7.0,
        'phase_lag': gaits.signed_lag('retrograde', 0.3)})[1]
