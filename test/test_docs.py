"""The documentation site builds without a warning, its examples pass as doctests, and its
node page holds every row of every node's parameter and topic tables.

The site is built once per run: here, from a copy of docs/, or, where ``MULTILEG_DOCS_BUILD``
names the output of a build of this checkout's docs/ (``.ci/run`` makes one, with warnings as
errors, before the suites), read from there: ``html/`` and ``doctest/`` beside each other.
"""

from html.parser import HTMLParser
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys

import pytest
import yaml

from multileg_ros.ros import bag_recorder, controller_node, gait_node, sim_node
from multileg_ros.ros.interfaces import type_name

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
BUILT = os.environ.get('MULTILEG_DOCS_BUILD')

# What the site reads from beside docs/: the version, the changelog, the launch file.
READ_BESIDE_DOCS = ('package.xml', 'CHANGELOG.rst', 'launch')

NODES = {'sim_node': sim_node, 'gait_node': gait_node, 'controller_node': controller_node,
         'bag_recorder': bag_recorder}


class TableRows(HTMLParser):
    """The text of each cell of each table row of an HTML page."""

    def __init__(self):
        super().__init__()
        self.rows, self.row, self.cell = [], None, None

    def handle_starttag(self, tag, attrs):
        if tag == 'tr':
            self.row = []
        elif tag in ('td', 'th') and self.row is not None:
            self.cell = []

    def handle_endtag(self, tag):
        if tag in ('td', 'th') and self.cell is not None:
            self.row.append(' '.join(''.join(self.cell).split()))
            self.cell = None
        elif tag == 'tr' and self.row is not None:
            self.rows.append(self.row)
            self.row = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def sphinx(builder, source, out):
    """Build the site ``source`` with ``builder`` into ``out``; the builds of one source share
    their doctrees (``doctrees/`` beside ``source``), so that a second builder reads no page
    again, as ``.ci/run`` builds."""
    return subprocess.run([sys.executable, '-m', 'sphinx', '-n', '-W', '--keep-going',
                           '-d', str(source.parent / 'doctrees'), '-b', builder, str(source),
                           str(out)], capture_output=True, text=True, timeout=900)


def built_site():
    """``(docs source, html, doctest output)`` of the build ``MULTILEG_DOCS_BUILD`` names."""
    build = Path(BUILT)
    for page in (build / 'html' / 'index.html', build / 'doctest' / 'output.txt'):
        assert page.is_file(), f'MULTILEG_DOCS_BUILD={BUILT}: no {page.relative_to(build)}'
    return REPO / 'docs', build / 'html', build / 'doctest'


@pytest.fixture(scope='module')
def site(tmp_path_factory):
    """The site built from a copy of docs/ beside what it reads from the checkout
    (:data:`READ_BESIDE_DOCS`; the pictures are made in the copy, the package is the installed
    one), or the one ``MULTILEG_DOCS_BUILD`` names."""
    if BUILT:
        return built_site()[:2]
    tmp = tmp_path_factory.mktemp('docs')
    source = tmp / 'docs'
    for name in READ_BESIDE_DOCS:
        (shutil.copytree if (REPO / name).is_dir() else shutil.copy)(REPO / name, tmp / name)
    shutil.copytree(REPO / 'docs', source, ignore=shutil.ignore_patterns('_build',
                                                                         '_generated'))
    built = sphinx('html', source, tmp / 'html')
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr
    return source, tmp / 'html'


def table_rows(page):
    parser = TableRows()
    parser.feed(page.read_text())
    return parser.rows


def yaml_text(value):
    """A default as the page shows it, from the YAML value."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return '[' + ', '.join(value) + ']'
    if isinstance(value, str):
        return repr(value)
    return f'{value:g}' if isinstance(value, float) else str(value)


@pytest.mark.parametrize('node_name', NODES)
def test_the_parameter_page_holds_every_parameter_of_every_node(site, node_name):
    _, html = site
    rows = table_rows(html / 'nodes.html')
    config = yaml.safe_load((REPO / 'config' / f'{node_name}.yaml').read_text())
    defaults = config[node_name]['ros__parameters']
    by_name = {}
    for row in rows:
        if len(row) == 6:
            by_name.setdefault(row[0], []).append(row)
    for spec in NODES[node_name].PARAMETERS:
        wanted = [yaml_text(defaults[spec.name]), 'yes' if spec.read_only else 'no',
                  ' '.join(spec.description.split())]
        matching = [row for row in by_name.get(spec.name, ())
                    if [row[2], row[4], row[5]] == wanted]
        assert matching, (node_name, spec.name, wanted, by_name.get(spec.name))
        bounds = [value for value in (spec.minimum, spec.maximum)
                  if value is not None and abs(value) < 1e300]
        for value in bounds:
            assert f'{value:g}' in matching[0][3], (spec.name, matching[0][3])
        for choice in spec.choices or ():
            assert repr(choice) in matching[0][3], (spec.name, choice)


@pytest.mark.parametrize('node_name', ['sim_node', 'gait_node', 'controller_node'])
def test_the_node_page_holds_every_topic_and_service(site, node_name):
    _, html = site
    rows = table_rows(html / 'nodes.html')
    module = NODES[node_name]
    for spec in module.TOPICS:
        assert [spec.name, spec.direction, type_name(spec.message_type)] in [
            row[:3] for row in rows], spec.name
    for spec in getattr(module, 'SERVICES', ()):
        assert [spec.name, type_name(spec.service_type),
                ' '.join(spec.description.split())] in rows, spec.name


def test_the_pictures_are_made_by_the_commands_the_pages_show(site):
    source, html = site
    for name in ('snapshots_direct.png', 'snapshots_overlay.png', 'walk_direct.gif'):
        assert (source / '_generated' / name).stat().st_size > 1000
        assert (html / '_images' / name).is_file()
    assert (source / '_generated' / 'feedback_study' / 'sweep.csv').is_file()
    text = re.sub(r'<[^>]+>', '', (html / 'pictures.html').read_text())
    assert 'multileg animate --gait direct --t-end 300 --start 280' in ' '.join(text.split())


def test_the_examples_of_the_pages_pass_as_doctests(site, tmp_path):
    if BUILT:
        output = (built_site()[2] / 'output.txt').read_text()
    else:
        source, _ = site
        result = sphinx('doctest', source, tmp_path / 'doctest')
        assert result.returncode == 0, result.stdout[-3000:]
        output = (tmp_path / 'doctest' / 'output.txt').read_text()
    assert re.search(r'^\s*0 failures in tests\.?$', output, re.M), output[-3000:]
    assert 'tests in default' in output


# Measures, once the page has loaded, how wide each table is against the column that holds it.
TABLE_PROBE = '''<script>
window.addEventListener('load', function () {
  var widths = [];
  document.querySelectorAll('table.docutils').forEach(function (table) {
    widths.push([table.scrollWidth, table.parentElement.clientWidth]);
  });
  var out = document.createElement('pre');
  out.id = 'table-widths';
  out.textContent = JSON.stringify(widths);
  document.body.appendChild(out);
});
</script>'''


def table_widths_in_chromium(html, page, width=1400):
    """``[table width, column width]`` [px] of each table of ``page`` as headless Chromium
    lays it out in a window ``width`` px wide (the page's own CSS and theme)."""
    import json
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    assert chromium, 'the browser check needs chromium (apt install chromium)'
    probe = html / f'_probe_{page}'
    probe.write_text((html / page).read_text().replace('</body>', TABLE_PROBE + '</body>'))
    try:
        shown = subprocess.run([chromium, '--headless=new', '--no-sandbox', '--disable-gpu',
                                f'--window-size={width},900', '--virtual-time-budget=10000',
                                '--dump-dom', probe.as_uri()], capture_output=True, text=True,
                               timeout=120)
    finally:
        probe.unlink()
    found = re.search(r'<pre id="table-widths">([^<]*)</pre>', shown.stdout)
    assert found, shown.stderr[-2000:]
    return json.loads(found.group(1))


# Every page that holds a table (the next test holds the list to the site).
PAGES_WITH_TABLES = ['cli.html', 'controllers.html', 'install.html', 'launch.html', 'model.html',
                     'nodes.html', 'rviz.html', 'simulation_interfaces.html', 'time.html']


def test_the_browser_check_covers_every_page_with_a_table(site):
    _, html = site
    pages = sorted(page.name for page in html.glob('*.html')
                   if re.search(r'<table[^>]*class="[^"]*\bdocutils\b', page.read_text()))
    assert pages == PAGES_WITH_TABLES


@pytest.mark.parametrize('page', PAGES_WITH_TABLES)
def test_every_table_shows_every_column_at_1400_px_in_a_real_browser(site, page):
    _, html = site
    widths = table_widths_in_chromium(html, page)
    assert widths, f'no table on {page}'
    wider = [(k, table, column) for k, (table, column) in enumerate(widths) if table > column]
    assert not wider, f'{page}: tables wider than their column (index, px, px): {wider}'


def test_every_page_loads_its_scripts_from_the_build(site):
    """No network: MathJax and every other script come from the site's own files."""
    _, html = site
    for page in html.glob('*.html'):
        for source in re.findall(r'<script[^>]*\ssrc="([^"]+)"', page.read_text()):
            assert '://' not in source and not source.startswith('//'), (page.name, source)
            assert (page.parent / source.split('?')[0]).is_file(), (page.name, source)
    assert '_static/mathjax/tex-chtml.js' in (html / 'model.html').read_text()


def test_the_cli_reference_holds_every_option_of_every_command(site):
    import argparse
    from multileg_ros.cli.main import build_parser
    _, html = site
    text = (html / 'cli.html').read_text()
    commands = next(action for action in build_parser()._actions
                    if isinstance(action, argparse._SubParsersAction))
    for name, parser in commands.choices.items():
        assert f'id="multileg-{name}"' in text, name
        for action in parser._actions:
            for option in action.option_strings:
                if option not in ('-h', '--help'):
                    assert f'<span class="pre">{option}' in text, (name, option)


def test_the_launch_reference_holds_every_argument(site):
    import xml.etree.ElementTree as ElementTree
    _, html = site
    rows = {row[0]: row for row in table_rows(html / 'launch.html') if len(row) == 3}
    for arg in ElementTree.parse(REPO / 'launch' / 'walk.launch.xml').getroot().iter('arg'):
        assert rows[arg.get('name')][1:] == [arg.get('default'), arg.get('description')]


def test_the_api_reference_has_a_page_per_module(site):
    import pkgutil
    import multileg_ros.core
    import multileg_ros.ros
    _, html = site
    for package in (multileg_ros.core, multileg_ros.ros):
        for info in pkgutil.iter_modules(package.__path__):
            source = Path(package.__path__[0]) / f'{info.name}.py'
            if source.read_text().startswith('"""Moved'):
                continue
            page = html / 'api' / f'{package.__name__}.{info.name}.html'
            assert page.is_file(), page.name
            assert f'id="module-{package.__name__}.{info.name}"' in page.read_text()
