"""The package's structure: core, ros and cli subpackages, and no import cycle anywhere."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / 'multileg_ros'


def module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imported_modules(path, known):
    """Project modules ``path`` imports, at the top or inside functions (lazy imports too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f'{node.module}.{alias.name}' for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in known)
    return found


def import_graph():
    paths = {module_name(path): path for path in PACKAGE.rglob('*.py')}
    return {name: imported_modules(path, paths) - {name} for name, path in paths.items()}


def test_no_import_cycle():
    graph = import_graph()
    state = {}

    def visit(name, trail):
        state[name] = 'open'
        for target in sorted(graph[name]):
            if state.get(target) == 'open':
                cycle = trail[trail.index(target):] + [target]
                raise AssertionError('import cycle: ' + ' -> '.join(cycle))
            if target not in state:
                visit(target, trail + [target])
        state[name] = 'done'

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert 'multileg_ros.cli.main' in graph and len(graph) > 20


def test_core_imports_nothing_of_ros_or_cli():
    graph = import_graph()
    for name, targets in graph.items():
        if name.startswith('multileg_ros.core'):
            assert not {t for t in targets if t.startswith(('multileg_ros.ros',
                                                            'multileg_ros.cli'))}, name


def test_cli_subcommands_import_the_shared_helpers_not_main():
    graph = import_graph()
    for name, targets in graph.items():
        if name.startswith('multileg_ros.cli.') and name != 'multileg_ros.cli.main':
            assert 'multileg_ros.cli.main' not in targets, name
