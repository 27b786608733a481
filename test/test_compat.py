"""Humble by construction: the fallbacks for the API that Humble's rclpy 3.3 lacks run here,
with the newer API removed, and nothing needs a Python newer than 3.10 or a numpy newer than
1.21 (Ubuntu 22.04's).

Humble's rclpy, from its source (humble branch of ros2/rclpy):
- ``Node`` has ``add_on_set_parameters_callback`` but no ``add_post_set_parameters_callback``;
- ``rclpy.event_handler`` does not exist (``PublisherEventCallbacks`` is in
  ``rclpy.qos_event``); there is no ``rclpy.experimental``;
- ``InvalidParameterValueException.__init__`` calls ``Exception.__init__(self, message,
  parameter)``, so its text is the tuple of the two;
- ``ClockType`` is in ``rclpy.clock`` (as on every later distribution).
"""

import ast
from pathlib import Path
import subprocess
import sys
import types
import warnings

import pytest


REPO = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(REPO / 'multileg_ros').rglob('*.py'), *(REPO / 'test').glob('*.py'),
                  *(REPO / 'benchmarks').glob('*.py')])


class HumbleInvalidParameterValueException(Exception):
    """rclpy 3.3's InvalidParameterValueException, as its source defines it."""

    def __init__(self, parameter, value, reason, *args):
        Exception.__init__(
            self,
            'Invalid parameter value ({value}) for parameter. Reason: {reason}'.format(
                value=value, reason=reason), parameter, *args)


@pytest.mark.quick
def test_refusal_text_reads_humbles_exception_as_this_distributions():
    from rclpy.exceptions import InvalidParameterValueException
    from multileg_ros.ros.node_parameters import refusal_text
    reason = 'integration_step must be greater than 0, got -1.0'
    here = InvalidParameterValueException('integration_step', -1.0, reason)
    humble = HumbleInvalidParameterValueException('integration_step', -1.0, reason)
    assert str(humble) != str(here)
    assert refusal_text(humble) == refusal_text(here) == reason
    other = HumbleInvalidParameterValueException('offset', 'x', 'not a number')
    assert refusal_text(other) == 'offset = x refused: not a number'


@pytest.mark.nodes
@pytest.mark.parametrize('humble', [False, True])
def test_a_run_time_change_reaches_the_node_with_and_without_post_set_callbacks(
        monkeypatch, ros_context, humble):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from multileg_ros.ros.gait_node import GaitNode
    if humble:
        monkeypatch.delattr(Node, 'add_post_set_parameters_callback')
    assert hasattr(Node, 'add_post_set_parameters_callback') is not humble
    node = GaitNode(context=ros_context)
    try:
        assert node.gait.name == 'constant'
        result = node.set_parameters([Parameter('gait', value='retrograde'),
                                      Parameter('period', value=4.0)])
        assert all(r.successful for r in result)
        assert (node.gait.name, node.gait.period) == ('retrograde', 4.0)
        assert node.gait.phase_lag < 0.0
        refused = node.set_parameters([Parameter('amplitude', value=1999.5)])[0]
        assert not refused.successful and 'exceeds max_force 2000' in refused.reason
        assert node.gait.amplitude == 1.1
    finally:
        node.destroy_node()


@pytest.mark.nodes
@pytest.mark.parametrize('humble', [False, True])
def test_publishers_without_event_handlers_with_and_without_rclpy_event_handler(
        monkeypatch, ros_context, humble):
    from rclpy.node import Node
    from std_msgs.msg import String
    from multileg_ros.ros.node_main import publisher_without_event_handlers
    node = Node('compat_probe', context=ros_context)
    if humble:
        # Humble's rclpy.qos_event holds the class itself; there is no rclpy.event_handler.
        from rclpy.event_handler import PublisherEventCallbacks
        qos_event = types.ModuleType('rclpy.qos_event')
        qos_event.PublisherEventCallbacks = PublisherEventCallbacks
        monkeypatch.setitem(sys.modules, 'rclpy.qos_event', qos_event)
        monkeypatch.setitem(sys.modules, 'rclpy.event_handler', None)
        with pytest.raises(ImportError):
            import rclpy.event_handler  # noqa: F401
    try:
        before = len(list(node.waitables))
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')  # rclpy.qos_event is deprecated after Humble
            publisher = publisher_without_event_handlers(node, String, 'compat_topic', 10)
        assert len(list(node.waitables)) == before
        publisher.publish(String(data='x'))
        default = node.create_publisher(String, 'compat_other', 10)
        assert len(list(node.waitables)) > before, 'the default handlers are waitables'
        node.destroy_publisher(default)
    finally:
        node.destroy_node()


@pytest.mark.nodes
def test_no_executor_beyond_humbles_is_needed(monkeypatch, ros_context):
    from multileg_ros.ros import node_main
    from multileg_ros.ros.wait_set_executor import WaitSetExecutor
    from rclpy.executors import SingleThreadedExecutor
    monkeypatch.setitem(sys.modules, 'rclpy.experimental', None)
    assert isinstance(node_main.make_executor(ros_context, 'events'), SingleThreadedExecutor)
    assert isinstance(node_main.make_executor(ros_context, 'single'), SingleThreadedExecutor)
    assert isinstance(node_main.make_executor(ros_context), WaitSetExecutor)
    with pytest.raises(ValueError, match='must be one of wait-set, single, events'):
        node_main.make_executor(ros_context, 'multi')


@pytest.mark.quick
def test_the_package_needs_no_python_newer_than_3_10():
    """vermin's verdict on every module, test and benchmark."""
    paths = [str(REPO / folder) for folder in ('multileg_ros', 'test', 'benchmarks')]
    result = subprocess.run([str(Path(sys.executable).parent / 'vermin'), '--no-tips',
                             '--violations', '--target=3.10-', '--eval-annotations', *paths],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


# numpy names that arrived after 1.21 (from the release notes of 1.22 ... 2.3).
NUMPY_NEWER = {
    'exceptions', 'dtypes', 'trapezoid', 'concat', 'permute_dims', 'pow', 'acos', 'asin',
    'atan', 'atan2', 'acosh', 'asinh', 'atanh', 'bitwise_left_shift', 'bitwise_right_shift',
    'bitwise_invert', 'isdtype', 'unique_all', 'unique_counts', 'unique_inverse',
    'unique_values', 'matrix_transpose', 'vecdot', 'vecmat', 'matvec', 'long', 'ulong',
    'astype', 'cumulative_sum', 'cumulative_prod', 'unstack', 'strings', 'matrix_norm',
    'vector_norm', 'svdvals', 'array_api',
}
# Keywords that arrived after 1.21, by function name.
NUMPY_NEWER_KEYWORDS = {
    'asarray': {'copy', 'device'}, 'array': {'device'}, 'quantile': {'method'},
    'percentile': {'method'}, 'nanquantile': {'method'}, 'nanpercentile': {'method'},
    'unique': {'equal_nan', 'sorted'}, 'isin': {'kind'}, 'in1d': {'kind'},
    'argmax': {'keepdims'}, 'argmin': {'keepdims'}, 'sort': {'stable'},
    'linspace': {'device'}, 'zeros': {'device'}, 'empty': {'device'}, 'ones': {'device'},
}


def numpy_uses(tree):
    """``(attribute path, keywords)`` of every ``np.X...`` / ``numpy.X...`` in ``tree``."""
    aliases = {'numpy'}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases |= {a.asname or a.name for a in node.names if a.name == 'numpy'}
    calls = {id(node.func): node for node in ast.walk(tree) if isinstance(node, ast.Call)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            parts, inner = [node.attr], node.value
            while isinstance(inner, ast.Attribute):
                parts.insert(0, inner.attr)
                inner = inner.value
            if isinstance(inner, ast.Name) and inner.id in aliases:
                call = calls.get(id(node))
                yield parts, {k.arg for k in call.keywords} if call else set()


@pytest.mark.quick
def test_the_package_needs_no_numpy_newer_than_1_21():
    found = []
    for path in SOURCES:
        for parts, keywords in numpy_uses(ast.parse(path.read_text())):
            if NUMPY_NEWER & set(parts):
                found.append(f'{path.name}: numpy.{".".join(parts)}')
            late = keywords & NUMPY_NEWER_KEYWORDS.get(parts[-1], set())
            if late:
                found.append(f'{path.name}: numpy.{".".join(parts)}({", ".join(late)}=)')
    assert not found, found


@pytest.mark.quick
def test_the_numpy_check_sees_what_it_looks_for():
    tree = ast.parse('import numpy as xp\nxp.trapezoid(y)\nxp.quantile(a, 0.5, method="x")\n'
                     'xp.linalg.vector_norm(v)\n')
    seen = [(parts, keywords) for parts, keywords in numpy_uses(tree)]
    assert (['trapezoid'], set()) in seen and (['quantile'], {'method'}) in seen
    assert (['linalg', 'vector_norm'], set()) in seen
