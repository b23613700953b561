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
The answer path's floor: what rclpy itself costs for the node's exact response (not a test).

For the plan-only answers of bench/node.py's round trips (10, 100 and
10,000 waypoints, the node's default parameters), built here by the node's
own functions (requests.parse_request, requests.make_plan and the
response's fields as node.py fills them), outside any node:

- rclpy.serialization.serialize_message of the response (the generated C
  convert_from_py, which reads every field through its Python property,
  then the CDR serialisation: what the node's send pays) and
  deserialize_message of those bytes (CDR, then convert_to_py, which calls
  every nested message's Python constructor and sets each field through
  its property setter: what the client's take pays), in ms and us per
  trajectory point;
- the generated classes' share of that: the Python constructors and
  property setters convert_to_py calls per point, and the getters
  convert_from_py calls, timed one by one (timeit) and summed per point;
- the same in child processes under ``python -O`` and with
  ``ROS_PYTHON_CHECK_FIELDS=1`` (the generated classes' field checks on).

Run with ``scripts/ros-env python bench/answer_floor.py [--sizes 10,100,10000]``.
"""

import argparse
import json
import os
import subprocess
import sys
import time
import timeit

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..'))

from node import request_path  # noqa: E402, I100
from pickplace_interfaces.srv import PlanPath  # noqa: E402
from pickplace_ros import messages  # noqa: E402
from pickplace_ros.client import make_request  # noqa: E402
from pickplace_ros.parameters import Config, PARAMETERS  # noqa: E402
from pickplace_ros.requests import make_plan, parse_request, summary  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

#: The round trips' sizes and path kinds (bench/node.py ROUND_TRIPS).
SIZES = {10: 'walk', 100: 'walk', 10000: 'helix'}
#: Per trajectory point, what convert_to_py constructs: (class, count) and the property
#: sets it makes; what convert_from_py reads (property gets).  Counted from the generated
#: C code of trajectory_msgs/MultiDOFJointTrajectoryPoint and its fields.
PER_POINT_CLASSES = (('MultiDOFJointTrajectoryPoint', 1), ('Transform', 1), ('Twist', 2),
                     ('Vector3', 5), ('Quaternion', 1), ('Duration', 1))
#: Fields per class, each set once by convert_to_py and read once by convert_from_py.
FIELDS = {'MultiDOFJointTrajectoryPoint': ('transforms', 'velocities', 'accelerations',
                                           'time_from_start'),
          'Transform': ('translation', 'rotation'), 'Twist': ('linear', 'angular'),
          'Vector3': ('x', 'y', 'z'), 'Quaternion': ('x', 'y', 'z', 'w'),
          'Duration': ('sec', 'nanosec')}


def exact_response(n):
    """Return (PlanPath.Response, setpoints) as the node answers n waypoints, plan only."""
    config = Config(**{name: (tuple(spec.default) if isinstance(spec.default, list)
                              else spec.default) for name, spec in PARAMETERS.items()})
    pts, radii = request_path(n, SIZES.get(n, 'walk'))
    job = parse_request(make_request(pts, radii), config)
    plan = make_plan(job, config)
    response = PlanPath.Response(success=True, motion_time=float(plan.trajectory.duration),
                                 planning_time=plan.planning_time)
    response.effective_blend_radii = [float(r) for r in plan.trajectory.effective_blend_radii]
    response.message = summary(plan) + '; plan only'
    response.trajectory = messages.trajectory_message(plan.points, job.frame_id,
                                                      config.joint_name)
    return response, len(plan.points)


def _best(fn, repeat):
    """Return the median of repeat wall times of fn(), s."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def class_costs(number=20000):
    """
    Return {'construct': us, 'set': us, 'get': us} per trajectory point of the generated classes.

    Each class's constructor with no arguments, and each of its property
    setters and getters, timed alone (best of 5 timeit runs), weighted by
    how often convert_to_py / convert_from_py call it per point.
    """
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Quaternion, Transform, Twist, Vector3
    from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint

    classes = {c.__name__: c for c in (MultiDOFJointTrajectoryPoint, Transform, Twist,
                                       Vector3, Quaternion, Duration)}
    out = {'construct': 0.0, 'set': 0.0, 'get': 0.0}
    for name, count in PER_POINT_CLASSES:
        cls = classes[name]
        msg = cls()

        def per_call(stmt):
            return min(timeit.repeat(stmt, number=number, repeat=5)) / number * 1e6

        out['construct'] += count * per_call(cls)
        for field in FIELDS[name]:
            value = getattr(msg, field)
            out['set'] += count * per_call(lambda: setattr(msg, field, value))
            out['get'] += count * per_call(lambda: getattr(msg, field))
    return out


def measure(sizes, repeat):
    """Return {'sizes': [per size: points, bytes, serialize, deserialize (s)], 'classes'}."""
    rows = []
    for n in sizes:
        response, count = exact_response(n)
        raw = serialize_message(response)
        reps = max(3, repeat // (1 + count // 5000))
        rows.append({
            'waypoints': n, 'points': count, 'bytes': len(raw),
            'serialize': _best(lambda: serialize_message(response), reps),
            'deserialize': _best(lambda: deserialize_message(raw, PlanPath.Response), reps),
        })
    return {'sizes': rows, 'classes': class_costs()}


VARIANTS = (('default', [], {}), ('python -O', ['-O'], {}),
            ('ROS_PYTHON_CHECK_FIELDS=1', [], {'ROS_PYTHON_CHECK_FIELDS': '1'}))


def run(sizes=tuple(SIZES), repeat=21):
    """Measure every variant, each in a child process; return {variant: measure()}."""
    out = {}
    for name, flags, env in VARIANTS:
        cmd = [sys.executable] + flags + [os.path.abspath(__file__), '--child',
                                          '--sizes', ','.join(map(str, sizes)),
                                          '--repeat', str(repeat)]
        done = subprocess.run(cmd, check=True, capture_output=True, text=True,
                              env=dict(os.environ, **env))
        out[name] = json.loads(done.stdout.splitlines()[-1])
    return out


def table(results):
    """Return the Markdown lines of the floor: one row per variant and size."""
    lines = ['| variant | waypoints | setpoints | bytes | serialize [ms] | us/point '
             '| deserialize [ms] | us/point | constructors + setters [us/point] '
             '| getters [us/point] |', '|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|']
    for variant, got in results.items():
        cls = got['classes']
        for row in got['sizes']:
            per = 1e6 / row['points']
            lines.append(
                f'| {variant} | {row["waypoints"]} | {row["points"]} | {row["bytes"]} | '
                f'{row["serialize"] * 1e3:.2f} | {row["serialize"] * per:.2f} | '
                f'{row["deserialize"] * 1e3:.2f} | {row["deserialize"] * per:.2f} | '
                f'{cls["construct"] + cls["set"]:.2f} | {cls["get"]:.2f} |')
    return lines


def main(argv=None):
    """Print the floor table (or, as a child, one variant's figures as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--sizes', default=','.join(map(str, SIZES)))
    parser.add_argument('--repeat', type=int, default=21)
    parser.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    sizes = tuple(int(x) for x in args.sizes.split(','))
    if args.child:
        print(json.dumps(measure(sizes, args.repeat)))
        return None
    results = run(sizes, args.repeat)
    print(f'load average {os.getloadavg()[0]:.1f}')
    print('\n'.join(table(results)))
    return results


if __name__ == '__main__':
    main()
