# Copyright 2026 The pickplace_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The node's parameters: specs, descriptors, checks and the set callbacks.

PARAMETERS holds one ParameterSpec per parameter; check_parameter() is the
one check of a value (pure, unit-tested in-process); NodeParameters declares
them on a node, vets every set (pre/on/post callbacks) and keeps the Config
snapshot that a plan takes once.
"""

import copy
from dataclasses import dataclass
from dataclasses import replace
import math
import threading

from pickplace_ros.callbacks import guarded
from pickplace_ros.planner import MODES
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class ParameterSpec:
    """
    One parameter: its kind, default, unit, meaning and allowed range.

    kind is 'double', 'double_array' (six values: x, y, z, rx, ry, rz),
    'integer', 'string' or 'choice' (a string from choices).  low/high bound
    scalars (inclusive).
    """

    kind: str
    default: object
    unit: str
    description: str
    low: float = None
    high: float = None
    choices: tuple = ()


#: The rcl_interfaces ParameterType each kind is declared as (and keeps, whatever is tried).
DECLARED_TYPES = {
    'double': ParameterType.PARAMETER_DOUBLE,
    'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'integer': ParameterType.PARAMETER_INTEGER,
    'string': ParameterType.PARAMETER_STRING,
    'choice': ParameterType.PARAMETER_STRING,
}


#: Largest accepted limit (any unit): the planner squares and cubes limits, and at ~1e300
#: they overflow to a NaN speed; 1e9 m/s (or rad/s, /s^2, /s^3) is no physical limit.
MAX_LIMIT = 1e9


def _limit_spec(default, linear, angular, what):
    return ParameterSpec(
        'double_array', default, f'{linear}, {angular}',
        f'{what} limit per axis: x, y, z in {linear}, then rotation-vector rx, ry, rz in '
        f'{angular}; six finite values > 0 and <= {MAX_LIMIT:g}. Applies to the next plan.')


def _or_list(words):
    """Return 'a, b, c or d'."""
    return ', '.join(words[:-1]) + ' or ' + words[-1] if len(words) > 1 else ''.join(words)


#: Every parameter of the node, in declaration order.
PARAMETERS = {
    'max_velocity': _limit_spec([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], 'm/s', 'rad/s', 'Velocity'),
    'max_acceleration': _limit_spec([5.0, 5.0, 5.0, 8.0, 8.0, 8.0], 'm/s^2', 'rad/s^2',
                                    'Acceleration'),
    'max_jerk': _limit_spec([50.0, 50.0, 50.0, 80.0, 80.0, 80.0], 'm/s^3', 'rad/s^3', 'Jerk'),
    'update_rate': ParameterSpec(
        'double', 100.0, 'Hz',
        'Setpoint rate: the trajectory is sampled and streamed at this rate.', 1.0, 1000.0),
    'default_blend_radius': ParameterSpec(
        'double', 0.05, 'm',
        'Blend radius of every intermediate waypoint when a request gives no blend_radii.',
        0.0, 1000.0),
    'default_blend_angle': ParameterSpec(
        'double', 0.2, 'rad',
        'Orientation zone of every intermediate waypoint when a request gives no blend_angles.',
        0.0, math.pi),
    'blend_mode': ParameterSpec(
        'choice', 'fast', '',
        f'Blend mode when a request gives none: {_or_list(list(MODES))}.', choices=MODES),
    'frame_id': ParameterSpec(
        'string', 'world', '',
        'Frame of a request whose path.header.frame_id is empty: not empty, no leading /, '
        'no whitespace or control characters.'),
    'joint_name': ParameterSpec(
        'string', 'end_effector', '', 'joint_names[0] of the streamed and returned trajectories.'),
    'max_waypoints': ParameterSpec(
        'integer', 10000, '', 'Most poses a request may have.', 2, 1_000_000),
    'max_queued_goals': ParameterSpec(
        'integer', 8, '',
        'Most ~/execute_path goals that may wait behind the running motion; more are '
        'rejected (0: a goal is accepted only when nothing moves).', 0, 1000),
}


@dataclass(frozen=True)
class Config:
    """A consistent snapshot of the parameters, taken once per plan (units as PARAMETERS)."""

    max_velocity: tuple
    max_acceleration: tuple
    max_jerk: tuple
    update_rate: float
    default_blend_radius: float
    default_blend_angle: float
    blend_mode: str
    frame_id: str
    joint_name: str
    max_waypoints: int
    max_queued_goals: int


def short(text, limit=40):
    """Return repr(text) cut to about limit characters (requests may carry huge strings)."""
    text = str(text)
    if len(text) > limit:
        return repr(text[:limit]) + f'... ({len(text)} characters)'
    return repr(text)


def _is_number(value):
    return not isinstance(value, bool) and isinstance(value, (int, float))


def _check_array(name, value):
    if isinstance(value, (str, bytes, bool)) or not hasattr(value, '__len__'):
        return None, f'{name} must be an array of 6 numbers, got {short(value)}'
    items = list(value)
    if len(items) != 6:
        return None, f'{name} must have 6 entries (x, y, z, rx, ry, rz), got {len(items)}'
    for i, x in enumerate(items):
        if not _is_number(x):
            return None, f'{name}[{i}] = {short(x)} is not a number'
        if not (math.isfinite(x) and x > 0.0):
            return None, f'{name}[{i}] = {float(x)!r}: limits must be finite and > 0'
        if x > MAX_LIMIT:
            return None, (f'{name}[{i}] = {float(x)!r}: limits must be at most {MAX_LIMIT:g} '
                          '(the planner squares and cubes them)')
    return tuple(float(x) for x in items), None


def _check_scalar(name, value, spec):
    if not _is_number(value):
        return None, f'{name} must be a number, got {short(value)}'
    if spec.kind == 'integer' and not isinstance(value, int):
        return None, f'{name} must be an integer, got {value!r}'
    if spec.kind == 'double':
        value = float(value)
        if not math.isfinite(value):
            return None, f'{name} = {value!r} is not finite'
    if not spec.low <= value <= spec.high:
        unit = f' {spec.unit}' if spec.unit else ''
        return None, f'{name} = {value!r}{unit} is out of range [{spec.low:g}, {spec.high:g}]'
    return value, None


def check_parameter(name, value, spec):
    """
    Return (python value, None) for an acceptable value, or (None, reason).

    value is a rclpy Parameter value as set (an int where a double is
    declared is accepted and converted).
    """
    if spec.kind == 'double_array':
        return _check_array(name, value)
    if spec.kind in ('double', 'integer'):
        return _check_scalar(name, value, spec)
    if not isinstance(value, str):
        return None, f'{name} must be a string, got {short(value)}'
    if spec.kind == 'choice' and value not in spec.choices:
        return None, f'{name} = {short(value)} is not one of {", ".join(spec.choices)}'
    if spec.kind == 'string':
        return _check_name(name, value)
    return value, None


def _check_name(name, value):
    """Check a string parameter that names something (a joint, a frame): (value, reason)."""
    if name == 'joint_name' and not value:
        return None, 'joint_name must not be empty'
    if name != 'frame_id':
        return value, None
    # The frame of every answer to a request without one: '' is no frame (RViz and tf2
    # refuse it), tf2 refuses a leading '/', and whitespace or control characters make a
    # name no tool can type or match.
    if not value:
        return None, 'frame_id must not be empty (the frame of requests that give none)'
    if value.startswith('/'):
        return None, f"frame_id = {short(value)}: a tf2 frame id does not start with '/'"
    odd = [c for c in value if c.isspace() or not c.isprintable()]
    if odd:
        return None, (f'frame_id = {short(value)}: contains whitespace or a control '
                      f'character ({odd[0]!r})')
    return value, None


def descriptor(name, spec):
    """Return the ParameterDescriptor of one parameter (its declared type included)."""
    text = spec.description + (f' Unit: {spec.unit}.' if spec.unit else '')
    # Dynamic typing: `ros2 param set ... 2` sends an INTEGER for a double and a
    # params file may hold `100` for `100.0`; the on-set callback does the type checks.
    desc = ParameterDescriptor(name=name, description=text, dynamic_typing=True,
                               type=DECLARED_TYPES[spec.kind])
    if spec.kind == 'double':
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        desc.additional_constraints = 'a number (integers accepted)'
    elif spec.kind == 'integer':
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    elif spec.kind == 'double_array':
        desc.additional_constraints = (f'6 finite numbers > 0 and <= {MAX_LIMIT:g} '
                                       '(integers accepted)')
    elif spec.kind == 'choice':
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    return desc


def as_double(param):
    """Return param with INTEGER (array) values turned into DOUBLE (array), else param."""
    if param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(x) for x in param.value])
    return param


def check_set(parameters, specs=PARAMETERS):
    """
    Vet a set of rclpy Parameters (all or none); return (changes dict, None) or (None, reason).

    Names not in specs (use_sim_time and friends, rclpy's) pass unchecked.
    """
    changes = {}
    for param in parameters:
        spec = specs.get(param.name)
        if spec is None:
            continue
        if param.type_ == Parameter.Type.NOT_SET:
            return None, f'{param.name} cannot be undeclared'
        value, reason = check_parameter(param.name, param.value, spec)
        if reason is not None:
            return None, reason
        changes[param.name] = value
    return changes, None


#: The declared descriptors, copied out by reported_descriptor().
DESCRIPTORS = {name: descriptor(name, spec) for name, spec in PARAMETERS.items()}


def reported_descriptor(name, stored):
    """
    Return the descriptor a node reports for name: a copy of the declared one, or stored.

    For the node to override Node.describe_parameter with.  Every parameter
    keeps its declared type whatever is tried: rclpy 7.1 (dynamic typing)
    writes the tried type into the descriptor describe_parameter() returns,
    before the on-set callback can reject the value; a fresh copy each time
    leaves nothing for it to spoil.  Other names (rclpy's) get stored.
    """
    declared = DESCRIPTORS.get(name)
    return stored if declared is None else copy.deepcopy(declared)


class NodeParameters:
    """The parameters of one node: declared, vetted on every set, snapshot in a Config."""

    def __init__(self, node, on_error):
        """Declare PARAMETERS on node; on_error(where) logs an exception being handled."""
        self._node = node
        self._on_error = on_error
        self._lock = threading.Lock()
        self._config = None
        # The on-set callback also vets the values from params files and
        # --ros-args at declaration: a bad config fails the start, loudly.
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)
        values = {}
        for name, spec in PARAMETERS.items():
            param = node.declare_parameter(name, spec.default, descriptor(name, spec))
            values[name], _ = check_parameter(name, param.value, spec)
        # Store integers given for doubles (params file, --ros-args) as doubles.
        ints = [as_double(node.get_parameter(name)) for name, spec in PARAMETERS.items()
                if spec.kind in ('double', 'double_array')]
        ints = [p for p in ints if p.type_ != node.get_parameter(p.name).type_]
        if ints:
            node.set_parameters(ints)
        with self._lock:
            self._config = Config(**values)

    def config(self):
        """Return the current snapshot (a Config)."""
        with self._lock:
            return self._config

    def _pre_set(self, parameters):
        """Turn integers into doubles for double parameters (`ros2 param set ... 2`)."""
        out = []
        for param in parameters:
            spec = PARAMETERS.get(param.name)
            if spec is not None and spec.kind in ('double', 'double_array'):
                param = as_double(param)
            out.append(param)
        return out

    def _on_set(self, parameters):
        try:
            _, reason = check_set(parameters)
        except Exception as exc:  # noqa: B902 (nothing may escape a callback)
            self._on_error('parameter check')
            reason = f'internal error: {exc}'
        if reason is not None:
            self._node.get_logger().warning(f'rejected parameter: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, parameters):
        """Apply accepted values to the configuration the next plan uses."""
        with guarded(self._on_error, 'parameter update'):
            changes, _ = check_set(parameters)
            with self._lock:
                if not changes or self._config is None:
                    return  # declaration: __init__ builds the first Config itself
                self._config = replace(self._config, **changes)
            self._node.get_logger().info('parameters set (next plan): ' + ', '.join(
                f'{k}={v!r}' for k, v in changes.items()))
