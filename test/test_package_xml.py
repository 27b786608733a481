"""Every dependency in package.xml resolves on Ubuntu 22.04 (Humble) and 24.04 (Jazzy), one key
at a time: a ROS package of each distribution, or a rosdep key with a rule for Ubuntu jammy
and noble.  The fixture holds rosdistro's own entries for the keys (see its ``source``)."""

from pathlib import Path
from xml.etree import ElementTree

import pytest
import yaml

pytestmark = pytest.mark.quick

REPO = Path(__file__).resolve().parent.parent
FIXTURE = yaml.safe_load((Path(__file__).parent / 'fixtures' / 'rosdistro'
                          / 'package_dependencies.yaml').read_text())
UBUNTU = {'humble': 'jammy', 'jazzy': 'noble', 'kilted': 'noble'}
DEPEND_TAGS = ('depend', 'build_depend', 'exec_depend', 'test_depend', 'buildtool_depend',
               'doc_depend')


def dependencies():
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    return [(element.tag, element.text.strip()) for element in root if element.tag in
            DEPEND_TAGS]


def rosdep_resolves(rule, codename):
    """Whether rosdep resolves ``rule`` for Ubuntu ``codename`` (its rules: a list of
    packages, a ``pip`` or ``apt`` installer block, or a mapping by codename; ``*`` for any
    OS or any codename)."""
    for_os = rule.get('ubuntu', rule.get('*'))
    if isinstance(for_os, dict) and not ({'pip', 'apt', 'packages'} & set(for_os)):
        for_os = for_os.get(codename, for_os.get('*'))
    if isinstance(for_os, list):
        return bool(for_os)
    if isinstance(for_os, dict):
        installer = for_os.get('pip', for_os.get('apt', for_os))
        return bool(installer.get('packages'))
    return False


def test_the_fixture_is_rosdistros_for_every_key():
    names = {name for _, name in dependencies()}
    known = set(FIXTURE['rosdep']) | set().union(*map(set, FIXTURE['distributions'].values()))
    assert names <= known, f'not in the fixture (add rosdistro\'s entry): {names - known}'


@pytest.mark.parametrize('tag, name', dependencies())
@pytest.mark.parametrize('distribution', ['humble', 'jazzy', 'kilted'])
def test_each_dependency_resolves(distribution, tag, name):
    if name in FIXTURE['rosdep']:
        rule = FIXTURE['rosdep'][name]['rule']
        assert rosdep_resolves(rule, UBUNTU[distribution]), (name, rule)
        assert name not in FIXTURE['distributions'][distribution]
    else:
        assert name in FIXTURE['distributions'][distribution], \
            f'{name} is no package of {distribution} and no rosdep key'


@pytest.mark.parametrize('rule, codename, expected', [
    ({'ubuntu': ['python3-numpy']}, 'jammy', True),
    ({'ubuntu': {'pip': {'packages': ['rosbags']}}}, 'noble', True),
    ({'*': {'pip': {'packages': ['yourdfpy']}}}, 'jammy', True),
    ({'ubuntu': {'jammy': ['python3-colcon-meson']}}, 'noble', False),
    ({'ubuntu': {'jammy': ['python3-colcon-meson']}}, 'jammy', True),
    ({'debian': ['x']}, 'noble', False),
    ({'ubuntu': {'noble': None, '*': ['y']}}, 'noble', False),
])
def test_the_resolver_reads_rosdeps_rules(rule, codename, expected):
    assert rosdep_resolves(rule, codename) is expected


# Python modules and the rosdep keys that bring them.
MODULE_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
               'matplotlib': 'python3-matplotlib', 'yaml': 'python3-yaml',
               'rosbags': 'python3-rosbags-pip', 'pytest': 'python3-pytest',
               'yourdfpy': 'python3-yourdfpy-pip', 'PIL': 'python3-pil',
               'llvmlite': 'python3-numba'}  # numba's own compiler, which it brings
# No rosdep key: pip-installed where wanted (docs/install.md says so), imported only where used.
WITHOUT_KEY = {'vermin': 'the Python-version check of test_compat.py',
               'dask': 'multileg sweep --engine dask',
               'imageio_ffmpeg': 'MP4s of multileg animate (or a system ffmpeg, rosdep key '
                                 'ffmpeg)'}


def imported_modules(paths):
    import ast
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                yield from (alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                yield node.module.split('.')[0]


def test_every_third_party_import_is_declared():
    """Each module the package or its tests import is the standard library, the package, a
    ROS package named in package.xml, or a module whose rosdep key package.xml names."""
    import sys
    declared = {name for _, name in dependencies()}
    local = {'multileg_ros'} | {path.stem for path in (REPO / 'test').glob('*.py')}
    sources = list((REPO / 'multileg_ros').rglob('*.py')) + list((REPO / 'test').glob('*.py'))
    missing = set()
    for module in set(imported_modules(sources)):
        if module in sys.stdlib_module_names or module in local or module in WITHOUT_KEY:
            continue
        if module in MODULE_KEYS:
            if MODULE_KEYS[module] not in declared:
                missing.add(f'{module} ({MODULE_KEYS[module]})')
        elif module not in declared:
            missing.add(module)
    assert not missing, missing
