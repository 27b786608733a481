"""The README's two commands and what CI runs stay the same."""

from pathlib import Path
import re

import pytest


REPO = Path(__file__).resolve().parent.parent


def readme_commands(page='README.md'):
    text = (REPO / page).read_text()
    section = text.split('## On a fresh machine', 1)[1].split('\n## ', 1)[0]
    return [line.strip() for line in section.splitlines() if line.startswith('    ')]


@pytest.mark.quick
def test_the_installation_page_gives_the_readmes_two_commands():
    assert readme_commands('docs/install.md') == readme_commands()


@pytest.mark.quick
def test_ci_runs_the_readme_set_up_and_test_command():
    setup, tests = readme_commands()
    ci = (REPO / '.ci' / 'run').read_text()
    install = re.search(r"pip install (-e '[^']+')", setup).group(1)
    assert re.search(r'pip install --quiet ' + re.escape(install), ci)
    assert 'python3 -m venv .venv' in setup and 'python3 -m venv .venv' in ci
    assert tests in ci.splitlines()
    assert setup.endswith('multileg demo --out results')
    for environment in ('.venv', '.venv-jazzy'):
        assert f'{environment}/bin/multileg interfaces build || exit 1' in [
            line.strip() for line in ci.splitlines()]
    assert '.venv/bin/multileg interfaces build && ' in setup


@pytest.mark.slow
def test_the_readmes_controller_runs_offline_and_is_the_docs(tmp_path):
    from helpers import multileg
    text = (REPO / 'README.md').read_text()
    code = text.split('```python\n', 1)[1].split('```', 1)[0]
    assert code in (REPO / 'docs' / 'controllers.md').read_text()
    assert 18 <= len(code.splitlines()) <= 24  # a whole controller in about 20 lines
    (tmp_path / 'my_controllers.py').write_text(code)
    result = multileg('simulate', '--controller', f'{tmp_path / "my_controllers.py"}:SteadySpeed',
                      '--set', 'target_speed=1.6', '--t-end', '120', '--out', tmp_path / 'run')
    assert result.returncode == 0, result.stderr
    import json
    metrics = json.loads((tmp_path / 'run' / 'metrics.json').read_text())['SteadySpeed']
    assert abs(metrics['late_head_speed'] / 1.6 - 1.0) < 0.01
