"""Declaring and validating node parameters from one table per node.

Each node lists its parameters once, as :class:`ParameterSpec` rows; the defaults come from
``config/<node>.yaml`` (installed to ``share/multileg_ros/config``).  A set-parameters
callback refuses a value with a reason that names it.
"""

from dataclasses import dataclass
import math
import os
from pathlib import Path
import re
import sys

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterValueException
import yaml

PACKAGE = 'multileg_ros'


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its description, bounds and whether it may change at run time.

    ``minimum``/``maximum`` are inclusive unless ``exclusive_minimum`` is set; ``choices``
    restricts a string.
    """

    name: str
    description: str
    minimum: float = None
    maximum: float = None
    exclusive_minimum: bool = False
    read_only: bool = False
    choices: tuple = None

    def descriptor(self, default):
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if isinstance(default, bool) or (self.minimum is None and self.maximum is None):
            return descriptor
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.minimum), to_value=int(self.maximum), step=1)]
        elif isinstance(default, float):
            low = -sys.float_info.max if self.minimum is None else float(self.minimum)
            high = sys.float_info.max if self.maximum is None else float(self.maximum)
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=low, to_value=high, step=0.0)]
        return descriptor

    def problem(self, value):
        """Why ``value`` is refused, or ``None``."""
        if self.choices is not None:
            several = isinstance(value, (list, tuple))
            unknown = [v for v in (value if several else [value]) if v not in self.choices]
            if unknown:
                each = 'each entry of ' if several else ''
                return (f'{each}{self.name} must be one of {", ".join(self.choices)}, '
                        f'got {unknown[0]!r}')
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        if not math.isfinite(value):
            return f'{self.name} must be finite, got {value}'
        if self.minimum is not None:
            if self.exclusive_minimum and value <= self.minimum:
                return f'{self.name} must be greater than {self.minimum:g}, got {value}'
            if value < self.minimum:
                return f'{self.name} must be at least {self.minimum:g}, got {value}'
        if self.maximum is not None and value > self.maximum:
            return f'{self.name} must be at most {self.maximum:g}, got {value}'
        return None


def config_file(node_name):
    """Path of ``<node_name>.yaml``: installed share directory first, then the source tree."""
    candidates = []
    try:
        from ament_index_python.packages import (get_package_share_directory,
                                                 PackageNotFoundError)
        try:
            candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config')
        except (PackageNotFoundError, ValueError, LookupError, OSError):
            pass
    except ImportError:
        pass
    candidates.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    candidates.append(Path(__file__).resolve().parents[2] / 'config')
    override = os.environ.get('MULTILEG_ROS_CONFIG_DIR')
    if override:
        candidates.insert(0, Path(override))
    for directory in candidates:
        path = directory / f'{node_name}.yaml'
        if path.is_file():
            return path
    raise FileNotFoundError(f'no {node_name}.yaml in ' + ', '.join(map(str, candidates)))


def default_values(node_name):
    """The ``ros__parameters`` of ``config/<node_name>.yaml`` as a dict."""
    with open(config_file(node_name)) as stream:
        document = yaml.safe_load(stream)
    return document[node_name]['ros__parameters']


def declare(node, node_name, specs, validate=None, on_change=None, defaults=None):
    """Declare ``specs`` on ``node`` with the YAML defaults and install the validating callback.

    Parameters
    ----------
    defaults : dict, optional
        The defaults to declare with instead of ``config/<node_name>.yaml``'s (parameters
        that a node learns at start, such as a controller's).
    validate : callable, optional
        ``validate(candidate: dict) -> str or None``: checks that need several values; gets
        the values the node would have after the change.
    on_change : callable, optional
        ``on_change(parameters)`` with the accepted ``rclpy.parameter.Parameter`` list, after
        a change at run time; it must take the new values from that list.  It is rclpy's
        post-set callback from Iron on; on Humble, which has none, it is called once the
        change has been accepted, just before rclpy stores it.

    Returns
    -------
    dict
        The declared values by name.
    """
    if defaults is None:
        defaults = default_values(node_name)
    missing = [spec.name for spec in specs if spec.name not in defaults]
    if missing:
        raise KeyError(f'{node_name}.yaml lacks defaults for: {", ".join(missing)}')
    by_name = {spec.name: spec for spec in specs}
    declaring = True

    def on_set(parameters):
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            reason = spec.problem(parameter.value) if spec is not None else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        # rclpy declares the parameters one by one: the checks across parameters wait until
        # all are there (below), so that a refusal names the parameters really at fault.
        if validate is not None and not declaring:
            candidate = {name: node.get_parameter(name).value for name in by_name}
            candidate.update({p.name: p.value for p in parameters if p.name in by_name})
            reason = validate(candidate)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        if on_change is not None and not declaring and not post_set:
            on_change(parameters)
        return SetParametersResult(successful=True)

    post_set = on_change is not None and hasattr(node, 'add_post_set_parameters_callback')
    node.add_on_set_parameters_callback(on_set)
    try:
        declared = node.declare_parameters('', [
            (spec.name, defaults[spec.name], spec.descriptor(defaults[spec.name]))
            for spec in specs])
    except InvalidParameterValueException as error:
        raise ValueError(refusal_text(error)) from None
    declaring = False
    values = {parameter.name: parameter.value for parameter in declared}
    if validate is not None:
        reason = validate(values)
        if reason:
            raise ValueError(reason)
    if post_set:
        node.add_post_set_parameters_callback(on_change)
    return values


_RCLPY_REFUSAL = re.compile(r'Invalid parameter value \((?P<value>.*)\) for parameter\. '
                            r'Reason: (?P<reason>.*): (?P<name>[^:]+)$', re.S)


def refusal_text(error):
    """One line naming the parameter and its value, from rclpy's refusal at declaration.

    From Iron on the exception's text is ``'<message>: <name>'``; Humble's passes the message
    and the name as two arguments, so its text is their tuple.
    """
    text = str(error)
    if len(error.args) == 2 and all(isinstance(arg, str) for arg in error.args):
        text = f'{error.args[0]}: {error.args[1]}'
    match = _RCLPY_REFUSAL.match(text)
    if match is None:
        return str(error)
    name, value, reason = match['name'], match['value'], match['reason']
    if reason.startswith(f'{name} '):
        return reason
    return f'{name} = {value} refused: {reason}'
