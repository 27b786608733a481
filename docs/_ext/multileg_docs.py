"""Sphinx directives that print the nodes' interface from the code's own tables, and figures
made by the commands the page shows.

``node-parameters NODE``
    The node's ``PARAMETERS`` (:class:`multileg_ros.ros.node_parameters.ParameterSpec` rows)
    with the defaults of ``config/NODE.yaml``.
``node-topics NODE`` and ``node-services NODE``
    The node's ``TOPICS`` and ``SERVICES`` (:mod:`multileg_ros.ros.interfaces` rows).
``command-figure``
    Its content is one ``multileg`` command line writing ``{out}`` (with ``:file: NAME``, a
    directory holding the picture NAME); the directive runs it at build time, shows the
    command and includes the picture.
``command-output``
    The same without a picture: the command runs at build time, writing ``{out}``
    (``_generated/NAME``), and the page shows it; the roles below read what it wrote.

Roles that insert a number, so that no figure of a page is typed by hand:

``{output}`PATH KEY [REDUCTION [OTHER]] [where CONDITION ...] [as FORMAT]```
    A value from a file a command of the build wrote (``PATH`` under ``_generated/``).  A
    CSV file: ``KEY`` is a column, ``REDUCTION`` one of :data:`REDUCTIONS` (``range`` gives
    ``MIN–MAX``, ``count`` the number of rows, 0 where none) over the rows that meet every
    ``CONDITION`` (``NAME<VALUE``, ``|NAME|>=VALUE`` ..., with ``<``, ``<=``, ``=``, ``>=``,
    ``>``), or one of :data:`PAIR_REDUCTIONS` of ``KEY`` against a second column ``OTHER``
    (``k power-exponent offset``: ``p`` of the least-squares ``k ≈ a offset^p``;
    ``period at-largest k``: the period of the row with the largest ``k``).  A JSON file:
    ``KEY`` is a dotted path (``roots.0.critical_value``).
    ``FORMAT`` is a Python format specification (default ``g``).
``{default}`FIELD [as FORMAT]```
    A field of :data:`multileg_ros.core.defaults.DEFAULTS`.
``{value}`module.NAME [as FORMAT]```
    A constant of the code.
"""

import csv
import importlib
import importlib.util
import json
import math
import operator
from pathlib import Path
import re
import shlex
import shutil
import statistics
import subprocess
import sys

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective, SphinxRole

NODE_MODULES = {'sim_node': 'multileg_ros.ros.sim_node',
                'gait_node': 'multileg_ros.ros.gait_node',
                'controller_node': 'multileg_ros.ros.controller_node',
                'bag_recorder': 'multileg_ros.ros.bag_recorder'}
# Each table's columns and their shares of the page's width [%]: the cells wrap within them.
PARAMETER_COLUMNS = ('parameter', 'type', 'default', 'range', 'read-only', 'description')
PARAMETER_WIDTHS = (18, 8, 13, 14, 8, 39)
TOPIC_COLUMNS = ('topic', 'direction', 'type', 'QoS', 'when', 'description')
TOPIC_WIDTHS = (14, 11, 18, 16, 13, 28)
SERVICE_COLUMNS = ('service', 'type', 'description')
SERVICE_WIDTHS = (26, 30, 44)
CLI_COLUMNS = ('option', 'default', 'description')
CLI_WIDTHS = (30, 14, 56)
LAUNCH_COLUMNS = ('argument', 'default', 'description')
LAUNCH_WIDTHS = (20, 20, 60)


def _number(value):
    if value == math.inf or value == -math.inf or abs(value) >= sys.float_info.max:
        return None
    return f'{value:g}'


def type_text(default):
    """The parameter type as ``ros2 param describe`` names it."""
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'integer'
    if isinstance(default, float):
        return 'double'
    if isinstance(default, list):
        return 'string array'
    return 'string'


def default_text(default):
    if isinstance(default, bool):
        return str(default).lower()
    if isinstance(default, list):
        return '[' + ', '.join(default) + ']'
    if isinstance(default, str):
        return repr(default)
    return f'{default:g}' if isinstance(default, float) else str(default)


def range_text(spec):
    """``0 < value <= 1``, ``one of: a, b``, or empty."""
    if spec.choices:
        return 'one of: ' + ', '.join(repr(choice) for choice in spec.choices)
    low = None if spec.minimum is None else _number(spec.minimum)
    high = None if spec.maximum is None else _number(spec.maximum)
    if low is None and high is None:
        return ''
    text = 'value'
    if low is not None:
        text = f'{low} {"<" if spec.exclusive_minimum else "<="} {text}'
    if high is not None:
        text = f'{text} <= {high}'
    return text


def parameter_rows(node_name):
    """The rows of a node's parameter table, in PARAMETER_COLUMNS order."""
    from multileg_ros.ros.node_parameters import default_values
    module = importlib.import_module(NODE_MODULES[node_name])
    defaults = default_values(node_name)
    return [(spec.name, type_text(defaults[spec.name]), default_text(defaults[spec.name]),
             range_text(spec), 'yes' if spec.read_only else 'no', spec.description)
            for spec in module.PARAMETERS]


def topic_rows(node_name):
    from multileg_ros.ros.interfaces import qos_text, type_name
    module = importlib.import_module(NODE_MODULES[node_name])
    return [(spec.name, spec.direction, type_name(spec.message_type), qos_text(spec.qos),
             spec.when or 'always', spec.description) for spec in module.TOPICS]


def service_rows(node_name):
    from multileg_ros.ros.interfaces import type_name
    module = importlib.import_module(NODE_MODULES[node_name])
    services = [(spec.name, type_name(spec.service_type), spec.description)
                for spec in (*getattr(module, 'SERVICES', ()),
                             *getattr(module, 'STANDARD_SERVICES', ()))]
    return services + [(spec.name, f'{type_name(spec.action_type)} (action)', spec.description)
                       for spec in getattr(module, 'STANDARD_ACTIONS', ())]


def table(columns, rows, literal_columns=(0,), widths=None):
    """A docutils table; the cells of ``literal_columns`` as inline code; ``widths``: each
    column's share of the page's width [%] (default: equal shares)."""
    body = nodes.tbody()
    for row in rows:
        line = nodes.row()
        for index, text in enumerate(row):
            paragraph = nodes.paragraph()
            paragraph += (nodes.literal(text=text) if index in literal_columns and text
                          else nodes.Text(text))
            line += nodes.entry('', paragraph)
        body += line
    head = nodes.thead()
    heading = nodes.row()
    for title in columns:
        heading += nodes.entry('', nodes.paragraph(text=title))
    head += heading
    group = nodes.tgroup(cols=len(columns))
    group += [nodes.colspec(colwidth=width) for width in widths or [1] * len(columns)]
    group += head
    group += body
    result = nodes.table(classes=['node-table', 'colwidths-given'])
    result += group
    return result


class _NodeTable(SphinxDirective):
    required_arguments = 1
    columns = ()
    literal_columns = (0,)
    widths = None

    def rows(self, node_name):
        raise NotImplementedError

    def run(self):
        node_name = self.arguments[0]
        if node_name not in NODE_MODULES:
            raise self.error(f'unknown node {node_name!r}; one of {", ".join(NODE_MODULES)}')
        rows = self.rows(node_name)
        if not rows:
            return [nodes.paragraph(text='None.')]
        return [table(self.columns, rows, self.literal_columns, self.widths)]


class NodeParameters(_NodeTable):
    columns = PARAMETER_COLUMNS
    literal_columns = (0, 2)
    widths = PARAMETER_WIDTHS

    def rows(self, node_name):
        return parameter_rows(node_name)


class NodeTopics(_NodeTable):
    columns = TOPIC_COLUMNS
    literal_columns = (0, 2)
    widths = TOPIC_WIDTHS

    def rows(self, node_name):
        return topic_rows(node_name)


class NodeServices(_NodeTable):
    columns = SERVICE_COLUMNS
    literal_columns = (0, 1)
    widths = SERVICE_WIDTHS

    def rows(self, node_name):
        return service_rows(node_name)


class _CommandDirective(SphinxDirective):
    """A directive whose content is one ``multileg`` command line writing ``{out}``
    (``_generated/NAME``)."""

    has_content = True

    def run_shown(self):
        """Run the command; its line, the ``_generated`` folder, the completed process, and
        the command as the page shows it."""
        command = ' '.join(line.strip() for line in self.content if line.strip())
        generated = Path(self.env.srcdir) / '_generated'
        generated.mkdir(exist_ok=True)
        result = run_command(command, generated / self.options['name'])
        shown = command.replace('{out}', self.options['name'])
        return command, generated, result, nodes.literal_block(shown, shown, language='console')


class CommandFigure(_CommandDirective):
    """Run the ``multileg`` command of the content (``{out}``: the picture it writes) and show
    both."""

    option_spec = {'name': directives.unchanged_required, 'alt': directives.unchanged,
                   'width': directives.unchanged, 'file': directives.unchanged}

    def run(self):
        name = self.options['name']
        command, generated, _, block = self.run_shown()
        # With :file:, {out} is a directory that the command writes the picture into.
        picture = generated / name / self.options['file'] if 'file' in self.options else (
            generated / name)
        uri = f'/_generated/{name}' + (f'/{self.options["file"]}' if 'file' in self.options
                                       else '')
        if not picture.is_file():
            raise ExtensionError(f'{command}: wrote no {picture.name}')
        image = nodes.image(uri=uri, alt=self.options.get('alt', block.astext()))
        if 'width' in self.options:
            image['width'] = self.options['width']
        return [block, image]


def run_command(command, out):
    """Run the ``multileg`` command line ``command``, ``{out}`` replaced by ``out``; raise
    :class:`ExtensionError` with its last line of stderr when it fails."""
    words = [word.replace('{out}', str(out)) for word in shlex.split(command)]
    if not words or words[0] != 'multileg':
        raise ExtensionError(f'not a multileg command: {command}')
    # Made again at every build, so that no output outlives the command that made it (a
    # resumable study would otherwise keep the points of an earlier build).
    if Path(out).is_dir():
        shutil.rmtree(out)
    elif Path(out).exists():
        Path(out).unlink()
    result = subprocess.run([sys.executable, '-m', 'multileg_ros.cli.main', *words[1:]],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise ExtensionError(f'{command}: exit {result.returncode}: '
                             + (result.stderr.strip().splitlines() or [''])[-1])
    return result


class CommandOutput(_CommandDirective):
    """Run the ``multileg`` command of the content, writing ``{out}`` (``_generated/NAME``),
    and show it; :class:`OutputValue` reads what it wrote.  ``:stdout:`` shows what it
    printed, ``:pictures: A.png B.png`` the pictures it wrote into the directory ``{out}``."""

    option_spec = {'name': directives.unchanged_required, 'stdout': directives.flag,
                   'pictures': directives.unchanged, 'alt': directives.unchanged}

    def run(self):
        name = self.options['name']
        command, generated, result, block = self.run_shown()
        shown_nodes = [block]
        if 'stdout' in self.options:
            printed = result.stdout.rstrip()
            shown_nodes.append(nodes.literal_block(printed, printed, language='text'))
        for picture in self.options.get('pictures', '').split():
            if not (generated / name / picture).is_file():
                raise ExtensionError(f'{command}: wrote no {picture}')
            shown_nodes.append(nodes.image(uri=f'/_generated/{name}/{picture}',
                                           alt=self.options.get('alt', picture)))
        return shown_nodes


def _default_text(action):
    """An option's default as the reference shows it."""
    if action.required:
        return 'required'
    if action.default is None or action.default == '==SUPPRESS==':
        return ''
    if isinstance(action.default, bool):
        return 'off' if action.default is False else 'on'
    if isinstance(action.default, (list, tuple)):
        return ' '.join(map(str, action.default)) or ''
    return number_text(action.default)


def _help_text(action):
    text = (action.help or '').replace('%%', '%')
    if action.choices and not isinstance(action.choices, dict):
        text = (text + ' ' if text else '') + '(' + ', '.join(map(str, action.choices)) + ')'
    return text


def cli_sections():
    """Per sub-command of ``multileg``: its name, help, usage and rows (option, default,
    description), from the parsers themselves."""
    import argparse
    from multileg_ros.cli.main import build_parser
    parser = build_parser()
    commands = next(action for action in parser._actions
                    if isinstance(action, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in commands._choices_actions}
    sections = []
    for name, sub in commands.choices.items():
        rows = []
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            spelling = ', '.join(action.option_strings) or action.metavar or action.dest
            if action.option_strings and action.nargs != 0:
                spelling += ' ' + (action.metavar or action.dest.upper())
            rows.append((spelling, _default_text(action), _help_text(action)))
        usage = ' '.join(sub.format_usage().split())[len('usage: '):]
        sections.append((name, helps.get(name) or '', usage, rows))
    return sections


class CliReference(SphinxDirective):
    """Every sub-command of ``multileg`` with every option and its default, from argparse."""

    def run(self):
        out = []
        for name, help_text, usage, rows in cli_sections():
            section = nodes.section(ids=[f'multileg-{name}'], names=[f'multileg {name}'])
            section += nodes.title(text=f'multileg {name}')
            if help_text:
                section += nodes.paragraph(text=help_text[0].upper() + help_text[1:] + '.')
            section += nodes.literal_block(usage, usage, language='text')
            section += table(CLI_COLUMNS, rows, literal_columns=(0, 1), widths=CLI_WIDTHS)
            out.append(section)
        return out


def launch_rows(path):
    """``(name, default, description)`` of each ``<arg>`` of a launch file."""
    import xml.etree.ElementTree as ElementTree
    root = ElementTree.parse(path).getroot()
    return [(arg.get('name'), arg.get('default', 'required'), arg.get('description', ''))
            for arg in root.iter('arg')]


# The nodes the topic graph draws: sim_node on the left, the others on the right.
GRAPH_NODES = ('sim_node', 'gait_node', 'controller_node', 'bag_recorder')


def graph_edges():
    """``(node, topic, publishes, type, QoS)`` of every topic of :data:`GRAPH_NODES`, from
    their TOPICS tables; bag_recorder's subscriptions are the topics its YAML records."""
    from multileg_ros.ros.interfaces import qos_text, type_name
    from multileg_ros.ros.node_parameters import default_values
    edges, types = [], {}
    for node_name in GRAPH_NODES:
        module = importlib.import_module(NODE_MODULES[node_name])
        for spec in getattr(module, 'TOPICS', ()):
            if spec.message_type is None:
                continue
            name = spec.name if spec.name.startswith('/') else '/' + spec.name
            types.setdefault(name, (type_name(spec.message_type), qos_text(spec.qos)))
            edges.append((node_name, name, spec.publishes))
    for topic in default_values('bag_recorder')['topics']:
        name = topic if topic.startswith('/') else '/' + topic
        if name in types:
            edges.append(('bag_recorder', name, False))
    return [(node, topic, publishes, *types[topic]) for node, topic, publishes in edges]


def draw_topic_graph(path):
    """The nodes and their topics (type and QoS), publishers to subscribers, as a picture."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    edges = graph_edges()
    topics = []
    for _, topic, _, _, _ in sorted(edges, key=lambda e: (e[0] != 'sim_node', not e[2])):
        if topic not in topics:
            topics.append(topic)
    details = {topic: (kind, qos) for _, topic, _, kind, qos in edges}
    others = [name for name in GRAPH_NODES if name != 'sim_node']
    height = 0.62 * len(topics) + 0.8
    fig, ax = plt.subplots(figsize=(12, height))
    ax.set_xlim(-0.15, 3.15)
    ax.set_ylim(-0.6, len(topics) - 0.4)
    ax.axis('off')
    topic_y = {topic: len(topics) - 1 - k for k, topic in enumerate(topics)}
    node_y = {'sim_node': (len(topics) - 1) / 2}
    for k, name in enumerate(others):
        node_y[name] = (len(topics) - 1) * (1 - (k + 0.5) / len(others))
    node_x = {name: (0.0 if name == 'sim_node' else 3.0) for name in GRAPH_NODES}
    box = dict(boxstyle='round,pad=0.4', fc='#dbe8f5', ec='#2b5d8a')
    for name in GRAPH_NODES:
        ax.text(node_x[name], node_y[name], name, ha='center', va='center', fontsize=11,
                bbox=box, zorder=3)
    for topic in topics:
        kind, qos = details[topic]
        ax.text(1.5, topic_y[topic], f'{topic}\n{kind}; {qos}', ha='center', va='center',
                fontsize=7.5, zorder=3,
                bbox=dict(boxstyle='round,pad=0.3', fc='#fdf3d8', ec='#a07a1f'))
    for node, topic, publishes, _, _ in edges:
        x_node = node_x[node] + (0.25 if node_x[node] == 0 else -0.25)
        x_topic = 0.78 if node_x[node] == 0 else 2.22
        start, end = ((x_node, node_y[node]), (x_topic, topic_y[topic])) if publishes else (
            (x_topic, topic_y[topic]), (x_node, node_y[node]))
        ax.annotate('', xy=end, xytext=start, zorder=1,
                    arrowprops=dict(arrowstyle='->', lw=0.8,
                                    color='#2b5d8a' if publishes else '#8a2b2b'))
    ax.set_title('nodes (blue) and topics (type; QoS): blue arrows publish, red subscribe',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class TopicGraph(SphinxDirective):
    """The picture of :func:`draw_topic_graph`, made at build time."""

    option_spec = {'alt': directives.unchanged}

    def run(self):
        generated = Path(self.env.srcdir) / '_generated'
        generated.mkdir(exist_ok=True)
        draw_topic_graph(generated / 'topic_graph.png')
        return [nodes.image(uri='/_generated/topic_graph.png',
                            alt=self.options.get('alt', 'the nodes and their topics'))]


# The runs the time table shows: (what is asked for, time_roles' arguments).
TIME_CASES = (
    ('real_time_factor 1 (the default)', dict(real_time_factor=1.0)),
    ('real_time_factor 1, publish_clock', dict(real_time_factor=1.0, publish_clock=True)),
    ('real_time_factor 10', dict(real_time_factor=10.0)),
    ('real_time_factor 0', dict(real_time_factor=0.0)),
    ('real_time_factor 0, sim_node alone', dict(real_time_factor=0.0, driven=False)),
    ('lock_step, any real_time_factor', dict(real_time_factor=1.0, lock_step=True)),
    ('use_sim_time', dict(real_time_factor=1.0, use_sim_time=True)),
)
TIME_COLUMNS = ('run', 'lock-step', 'sim_node publishes /clock', 'the driver follows /clock',
                'the others follow /clock')


def time_rows():
    """The answers of :func:`multileg_ros.core.time_rule.time_roles` for :data:`TIME_CASES`."""
    from multileg_ros.core.time_rule import time_roles

    def word(flag):
        return 'yes' if flag else 'no'
    rows = []
    for label, arguments in TIME_CASES:
        roles = time_roles(**arguments)
        rows.append((label, word(roles.lock_step), word(roles.sim_publishes_clock),
                     word(roles.driver_follows_clock) if arguments.get('driven', True) else '',
                     word(roles.others_follow_clock)))
    return rows


class TimeRuleTable(SphinxDirective):
    """Who owns time in each kind of run, from the time rule itself."""

    def run(self):
        return [table(TIME_COLUMNS, time_rows(), literal_columns=())]


class LaunchArguments(SphinxDirective):
    """The arguments of the launch file named (relative to the repository), from its XML."""

    required_arguments = 1

    def run(self):
        path = Path(self.env.srcdir).parent / self.arguments[0]
        self.env.note_dependency(str(path))
        return [table(LAUNCH_COLUMNS, launch_rows(path), literal_columns=(0, 1),
                      widths=LAUNCH_WIDTHS)]


REDUCTIONS = {'min': min, 'max': max, 'mean': statistics.fmean, 'median': statistics.median,
              'spread': lambda values: max(values) - min(values), 'only': None,
              'range': lambda values: (min(values), max(values)), 'count': len}


def power_law(xs, ys):
    """``(a, p)`` of the least-squares line through ``(log x, log y)``: ``y ≈ a x^p``."""
    if len(xs) < 2 or min(xs) <= 0 or min(ys) <= 0:
        raise ValueError('a power law needs two rows or more, every value positive')
    slope, intercept = statistics.linear_regression([math.log(x) for x in xs],
                                                    [math.log(y) for y in ys])
    return math.exp(intercept), slope


def power_misfit(xs, ys):
    """The largest relative deviation of a row from the fitted power law."""
    prefactor, exponent = power_law(xs, ys)
    return max(abs(y / (prefactor * x ** exponent) - 1.0) for x, y in zip(xs, ys))


# ``KEY REDUCTION OTHER``: KEY's values against OTHER's, row by row.
PAIR_REDUCTIONS = {
    'power-prefactor': lambda others, values: power_law(others, values)[0],
    'power-exponent': lambda others, values: power_law(others, values)[1],
    'power-misfit': power_misfit,
    'at-largest': lambda others, values: values[max(range(len(others)),
                                                     key=others.__getitem__)],
}
COMPARISONS = {'<=': operator.le, '>=': operator.ge, '<': operator.lt, '>': operator.gt,
               '=': operator.eq}
CONDITION = re.compile(r'^(\|?)([A-Za-z_][A-Za-z0-9_]*)\1(<=|>=|<|>|=)(.+)$')


def number_text(value, spec='g'):
    """``value`` formatted by ``spec``, exponents without padding (``1e-9``), a leading minus
    sign as U+2212 (as the pages write a negative number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    text = format(value, spec)
    text = re.sub(r'e([+-])0*(\d)', lambda m: 'e' + m.group(1).replace('+', '') + m.group(2),
                  text)
    return '\N{MINUS SIGN}' + text[1:] if text.startswith('-') else text


def _split_format(text):
    words = text.split()
    if len(words) >= 2 and words[-2] == 'as':
        return words[:-2], words[-1]
    return words, 'g'


def _condition(text):
    match = CONDITION.match(text)
    if not match:
        raise ValueError(f'cannot read the condition {text!r} (NAME<VALUE, |NAME|>=VALUE ...)')
    absolute, name, comparison, value = match.groups()
    target = float(value)

    def holds(row):
        cell = float(row[name])
        return COMPARISONS[comparison](abs(cell) if absolute else cell, target)
    return holds


def csv_value(path, words):
    """``KEY REDUCTION [OTHER] [where CONDITION ...]`` over the rows of the CSV file ``path``
    (``OTHER``, a second column, for :data:`PAIR_REDUCTIONS`)."""
    if len(words) < 2 or words[1] not in {**REDUCTIONS, **PAIR_REDUCTIONS}:
        raise ValueError('give COLUMN REDUCTION, REDUCTION one of '
                         f'{", ".join([*REDUCTIONS, *PAIR_REDUCTIONS])}')
    column, reduction = words[0], words[1]
    columns = [column]
    if reduction in PAIR_REDUCTIONS:
        if len(words) < 3 or words[2] == 'where':
            raise ValueError(f'{reduction} takes a second column: COLUMN {reduction} OTHER')
        columns.append(words[2])
    words = words[len(columns):]
    conditions = []
    if len(words) > 1:
        if words[1] != 'where' or len(words) == 2:
            raise ValueError(f'after the reduction: where CONDITION ..., got {words[1:]}')
        conditions = [_condition(word) for word in words[2:]]
    with open(path, newline='') as stream:
        rows = list(csv.DictReader(stream))
    for name in columns:
        if rows and name not in rows[0]:
            raise ValueError(f'{path.name} has no column {name!r}')
    kept = [row for row in rows if all(holds(row) for holds in conditions)]
    values = [float(row[column]) for row in kept]
    if reduction in PAIR_REDUCTIONS:
        if not values:
            raise ValueError(f'no row of {path.name} meets {" ".join(words[2:])}')
        return PAIR_REDUCTIONS[reduction]([float(row[columns[1]]) for row in kept], values)
    if reduction == 'count':
        return len(values)
    if not values:
        raise ValueError(f'no row of {path.name} meets {" ".join(words[2:])}')
    if reduction == 'only':
        if len(set(values)) != 1:
            raise ValueError(f'{column}: {len(set(values))} different values where one is '
                             'asked for')
        return values[0]
    return REDUCTIONS[reduction](values)


def json_value(path, words):
    """The entry at the dotted path ``words[0]`` of the JSON file ``path``."""
    if len(words) != 1:
        raise ValueError('a JSON file takes one dotted KEY')
    value = json.loads(Path(path).read_text())
    for key in words[0].split('.'):
        value = value[int(key)] if isinstance(value, list) else value[key]
    return value


def output_value(generated, text):
    """The text of ``{output}`TEXT```: a value read from a file under ``generated``."""
    words, spec = _split_format(text)
    if not words:
        raise ValueError('give PATH KEY ...')
    path = generated / words[0]
    if not path.is_file():
        raise ValueError(f'no {words[0]} under _generated/: the command that writes it runs '
                         'earlier in the page (command-figure, command-output)')
    value = (json_value if path.suffix == '.json' else csv_value)(path, words[1:])
    if isinstance(value, tuple):
        return path, '\N{EN DASH}'.join(number_text(bound, spec) for bound in value)
    return path, number_text(value, spec)


class _ValueRole(SphinxRole):
    def value(self):
        raise NotImplementedError

    def run(self):
        try:
            text = self.value()
        except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError,
                ImportError) as error:
            message = self.inliner.reporter.error(f'{{{self.name}}}`{self.text}`: {error}',
                                                  line=self.lineno)
            return [self.inliner.problematic(self.rawtext, self.rawtext, message)], [message]
        return [nodes.Text(text)], []


class OutputValue(_ValueRole):
    """``{output}`PATH KEY ...```: a number from a file a command of the build wrote."""

    def value(self):
        path, text = output_value(Path(self.env.srcdir) / '_generated', self.text)
        self.env.note_dependency(str(path))
        return text


class DefaultValue(_ValueRole):
    """``{default}`FIELD```: a field of ``DEFAULTS``."""

    def value(self):
        from multileg_ros.core.defaults import DEFAULTS
        words, spec = _split_format(self.text)
        if len(words) != 1:
            raise ValueError('give one field of DEFAULTS')
        return number_text(getattr(DEFAULTS, words[0]), spec)


class CodeValue(_ValueRole):
    """``{value}`module.NAME```: a constant of the code."""

    def value(self):
        words, spec = _split_format(self.text)
        if len(words) != 1 or '.' not in words[0]:
            raise ValueError('give one dotted name, module.NAME')
        parts = words[0].split('.')
        # The longest importable prefix is the module; the rest are attributes
        # (``multileg_ros.core.model.ChainParameters.n_links``).
        for split in range(len(parts) - 1, 0, -1):
            try:
                value = importlib.import_module('.'.join(parts[:split]))
            except ImportError:
                continue
            for name in parts[split:]:
                value = getattr(value, name)
            return number_text(value, spec)
        raise ImportError(f'no module in {words[0]!r}')


# The API reference: one page per module of these packages, and these modules.
API_PACKAGES = ('multileg_ros.core', 'multileg_ros.ros', 'multileg_ros.example_controllers')
API_MODULES = ('multileg_ros.animation', 'multileg_ros.dask_engine',
               'multileg_ros.controller_loader', 'multileg_ros.example_controllers')


def api_modules():
    """Every module the API reference has a page for (a module that only hands on its new
    home is left out)."""
    import pkgutil
    names = list(API_MODULES)
    for package in API_PACKAGES:
        path = importlib.util.find_spec(package).submodule_search_locations
        for info in pkgutil.iter_modules(path):
            source = Path(path[0]) / f'{info.name}.py'
            if source.is_file() and source.read_text().startswith('"""Moved'):
                continue
            names.append(f'{package}.{info.name}')
    return sorted(names)


def write_api_pages(app):
    """``api/<module>.rst`` for each of :func:`api_modules`, before the sources are read
    (written only where it changed; a page of a module that is gone is removed)."""
    folder = Path(app.srcdir) / 'api'
    folder.mkdir(exist_ok=True)
    wanted = {}
    for name in api_modules():
        title = f'``{name}``'
        wanted[folder / f'{name}.rst'] = f'{title}\n{"=" * len(title)}\n\n.. automodule:: {name}\n'
    for page in folder.glob('*.rst'):
        if page not in wanted:
            page.unlink()
    for page, text in wanted.items():
        if not page.is_file() or page.read_text() != text:
            page.write_text(text)


def setup(app):
    app.connect('builder-inited', write_api_pages)
    app.add_directive('node-parameters', NodeParameters)
    app.add_directive('node-topics', NodeTopics)
    app.add_directive('node-services', NodeServices)
    app.add_directive('command-figure', CommandFigure)
    app.add_directive('command-output', CommandOutput)
    app.add_directive('cli-reference', CliReference)
    app.add_directive('launch-arguments', LaunchArguments)
    app.add_directive('topic-graph', TopicGraph)
    app.add_directive('time-rule-table', TimeRuleTable)
    app.add_role('output', OutputValue())
    app.add_role('default', DefaultValue())
    app.add_role('value', CodeValue())
    return {'version': '1', 'parallel_read_safe': True, 'parallel_write_safe': True}
