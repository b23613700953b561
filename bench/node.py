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
Node benchmark: service round trip and setpoint stream of a real node process (not a test).

The node runs as a child process on its own ROS_DOMAIN_ID with discovery
limited to localhost; this process talks to it with the helpers of
pickplace_ros.client and ends it at the end.

- Round trip: plan-only ~/plan_path calls of random 3-D paths of 10 and 100
  waypoints and of a dense 10,000-waypoint helix (the response carries the
  whole trajectory sampled at the node's update_rate, 100 Hz here), against
  a small request (get_parameters) as the floor; and each stage of such an
  answer timed in this process (parse, plan, sample, build the points,
  serialise, deserialise, to arrays).
- Stream: executed plans at each update_rate (three runs each by default);
  every setpoint's arrival and publication time is recorded.
  Inter-arrival times, samples missing or repeated against the response's
  trajectory, and the delay between a setpoint's time (header.stamp +
  time_from_start, node's system clock) and its arrival; and the node's
  own publication lateness (its setpoint publisher's 'stream finished'
  line: publication time minus due time, every setpoint).
- Stream while the node answers a large plan-only call: a 250 Hz stream
  runs while a 10,000-waypoint plan is planned, sampled, converted and sent
  (the stream_while_planning row).

Run alone with ``scripts/ros-env python bench/node.py``; the stream part
alone (500 and 1000 Hz, 3 runs each, and the large call) with
``scripts/ros-env python bench/node.py --stream-only`` (about 3 minutes).
"""

import argparse
import gc
import os
import re
import subprocess
import sys
import tempfile
import time

from motion import walk
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from pickplace_ros import messages  # noqa: E402
from pickplace_ros.client import isolated_env, make_request  # noqa: E402
from pickplace_ros.client import pick_domain_id, PlannerSession  # noqa: E402

RATES = (100.0, 250.0, 500.0, 1000.0)
#: The executed path: a 3-D loop of about 7 s at the node's default limits.
STREAM_PATH = np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.1], [0.8, 0.8, 0.2], [0.0, 0.8, 0.3],
                        [0.0, 0.0, 0.4], [0.8, 0.0, 0.5], [0.8, 0.8, 0.6]])
STREAM_RADII = np.array([0.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.0])
#: Rates of the stream-only run (Hz), and the targets of issue 13 there: node-side
#: publication lateness p99 (s) at the highest rate.
STREAM_ONLY_RATES = (500.0, 1000.0)
LATENESS_TARGET = 0.2e-3
#: The stream while a large plan-only call is answered: rate (Hz), the plan's waypoints and
#: its update_rate (Hz; a 10,000-waypoint plan has more than MAX_SETPOINTS at 250 Hz, since
#: each corner takes a tenth of a second or more), the longest lateness allowed (s).
BUSY_RATE = 250.0
BUSY_WAYPOINTS = 10000
BUSY_PLAN_RATE = 100.0
BUSY_TARGET = 5e-3
#: A setpoint published this many periods late or more starts a stall (the publisher was not
#: running at its deadline: the setpoints due meanwhile go out at once, late, in order).
STALL_PERIODS = 1.5
#: The start of a stream (s) where the stalls gathered (docs/reliability.md).
STALL_EARLY = 0.25
#: How long the node may take to end, s: after a large plan it frees its objects for seconds.
CLOSE_TIMEOUT = 60.0
#: The node's line at the end of each stream (pickplace_ros/setpoints.py).
#: The longest publish() call of a stream, in the same line.
PUBLISH_CALL = re.compile(r'longest publish\(\) ([-\d.naninf]+) ms')
LATENESS_LINE = re.compile(r'stream finished: (\d+) setpoints.*publication lateness median '
                           r'([-\d.naninf]+), p99 ([-\d.naninf]+), max ([-\d.naninf]+) ms')


def _percentiles(x):
    """Return (median, p99, max) of x, nan for an empty x."""
    x = np.asarray(x, float)
    if x.size == 0:
        return float('nan'), float('nan'), float('nan')
    return float(np.median(x)), float(np.percentile(x, 99)), float(np.max(x))


def random_request_path(n, rng):
    """Return (waypoints (n, 3) m, radii (n,) m): a random walk with 0.05-0.3 m steps."""
    pts = walk(n, 3, 0.05, 0.3, rng)
    return pts, rng.uniform(0.0, 0.05, n)


def dense_request_path(n, spacing=0.002, radius=0.3, rise=0.1):
    """
    Return (waypoints (n, 3) m, radii (n,) m): a helix sampled every spacing m of arc.

    The helix has the given radius (m) and rises rise m a turn; every radius
    is 0.4 * spacing.  A dense path (a sampled curve, as from CAD or a
    vision system): the random walk of random_request_path at 10,000
    waypoints would take ~4,000 s, more setpoints than one plan may have.
    """
    phi = np.arange(n) * spacing / np.hypot(radius, rise / (2.0 * np.pi))
    pts = np.column_stack([radius * np.cos(phi), radius * np.sin(phi),
                           rise * phi / (2.0 * np.pi)])
    return pts, np.full(n, 0.4 * spacing)


#: Plan-only round trips: (waypoints, calls, path builder).  The 10,000-waypoint plans take
#: seconds each, so fewer calls.
ROUND_TRIPS = ((10, 100, 'walk'), (100, 100, 'walk'), (10000, 5, 'helix'))


def request_path(n, kind, seed=11):
    """Return (waypoints, radii) of the round-trip path kind ('walk' or 'helix') of n waypoints."""
    if kind == 'helix':
        return dense_request_path(n)
    return random_request_path(n, np.random.default_rng(seed))


def _median_time(call, repeat):
    """Return (median wall time of repeat calls of call(), s; the last call's result)."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), out


def dds_floor(client, calls=100):
    """
    Return the median round trip (s) of a small request to the node: get_parameters.

    The node's executor and Fast DDS with nothing to plan or convert: what
    no plan-only call can go below.
    """
    for _ in range(3):
        client.get_parameters(['update_rate'])
    return _median_time(lambda: client.get_parameters(['update_rate']), calls)[0]


def round_trip(client, n, calls, kind='walk', seed=11):
    """
    Time plan-only calls of an n-waypoint path of kind (request_path); return a dict of figures.

    Keys: waypoints, path (kind), calls, median / p99 / max (round trip, s),
    planning_median (the node's own planning_time, s), points (setpoints in
    each response), motion (s).
    """
    pts, radii = request_path(n, kind, seed)
    request = make_request(pts, radii)
    timeout = 60.0 + n * 0.05
    for _ in range(1 if n > 1000 else 3):  # warm-up: discovery, first allocations
        client.plan(request, timeout=timeout)
    times, planning = [], []
    response = None
    for _ in range(calls):
        response, dt = client.timed_plan(request, timeout=timeout)
        if not response.success:
            raise RuntimeError(f'plan_path failed: {response.message}')
        times.append(dt)
        planning.append(response.planning_time)
    med, p99, worst = _percentiles(times)
    return {'waypoints': n, 'path': kind, 'calls': calls, 'median': med, 'p99': p99,
            'max': worst, 'planning_median': float(np.median(planning)),
            'points': len(response.trajectory.points), 'motion': response.motion_time}


def stage_costs(params, n, kind='walk', seed=11, repeat=5):
    """
    Time each stage of a plan-only answer in this process, as the node and client run them.

    params: the node's parameters (max_velocity, max_acceleration, max_jerk,
    update_rate, blend_mode, default_blend_angle).  Stages (median of repeat, s): 'parse'
    (the request's path to arrays), 'plan' (plan_poses), 'sample' (at update_rate),
    'build' (the trajectory points), 'serialize' (rclpy's conversion of the
    response to the wire, what the node's send pays), 'deserialize' (rclpy's
    conversion back, what the client's take pays), 'arrays'
    (messages.trajectory_to_arrays of the received response).  Also
    'points' and 'bytes' (serialised size).
    """
    from pickplace_interfaces.srv import PlanPath
    from pickplace_ros.planner import Limits, plan_poses
    from rclpy.serialization import deserialize_message, serialize_message

    pts, radii = request_path(n, kind, seed)
    request = make_request(pts, radii)
    limits = Limits(params['max_velocity'], params['max_acceleration'], params['max_jerk'])
    out = {'waypoints': n}
    out['parse'], (positions, quaternions, _) = _median_time(
        lambda: messages.path_to_arrays(request.path), repeat)
    angles = np.full(n, params['default_blend_angle'])
    out['plan'], trajectory = _median_time(lambda: plan_poses(
        positions, quaternions, radii, angles, limits, mode=params['blend_mode']), repeat)
    out['sample'], (times, sample) = _median_time(
        lambda: trajectory.sample_uniform(params['update_rate']), repeat)
    out['build'], points = _median_time(
        lambda: messages.pose_trajectory_points(times, sample), repeat)
    response = PlanPath.Response(success=True, motion_time=float(trajectory.duration))
    response.trajectory = messages.trajectory_message(points, 'world', 'end_effector')
    out['serialize'], raw = _median_time(lambda: serialize_message(response), repeat)
    out['deserialize'], received = _median_time(
        lambda: deserialize_message(raw, PlanPath.Response), repeat)
    out['arrays'], _ = _median_time(
        lambda: messages.trajectory_to_arrays(received.trajectory), repeat)
    out['points'], out['bytes'] = len(points), len(raw)
    return out


#: The stages of stage_costs, in the order an answer goes through them.
STAGES = ('parse', 'plan', 'sample', 'build', 'serialize', 'deserialize', 'arrays')
#: Stage parameters read from the node.
STAGE_PARAMETERS = ('max_velocity', 'max_acceleration', 'max_jerk', 'update_rate',
                    'blend_mode', 'default_blend_angle')


def round_trips(client, sizes=ROUND_TRIPS, calls=None, progress=print):
    """
    Run round_trip and stage_costs for each (waypoints, calls, kind) of sizes.

    calls overrides the calls of the small sizes (100 by default; the 10,000-waypoint
    size keeps its own).  Returns (trips: round_trip's dicts, each with 'floor', the
    dds_floor measured once in the same run, s; stages: stage_costs's dicts, in the
    same order).
    """
    params = client.get_parameters(STAGE_PARAMETERS)
    floor = dds_floor(client)
    progress(f'  node: small-request round trip (get_parameters), median {floor * 1e3:.2f} ms')
    rows, stages = [], []
    for n, count, kind in sizes:
        count = count if calls is None or n > 1000 else calls
        progress(f'  node: {count} plan-only calls of {n} waypoints ({kind}) ...')
        row = round_trip(client, n, count, kind)
        stage = stage_costs(params, n, kind, repeat=3 if n > 1000 else 7)
        row['floor'] = floor
        rows.append(row)
        stages.append(stage)
        progress(f'  node: round trip {n:5d} waypoints: median {row["median"] * 1e3:.2f} ms, '
                 f'p99 {row["p99"] * 1e3:.2f} ms ({row["points"]} setpoints/response); '
                 + ', '.join(f'{k} {stage[k] * 1e3:.2f}' for k in STAGES) + ' ms')
    return rows, stages


def record_main(domain, out, timeout=120.0):
    """
    Record the node's ~/setpoints into out (.npz) in this process; return the exit status.

    Prints 'ready' once the subscription is matched, records until no
    setpoint came for 1 s after the first one, and saves t, stamp, sent and
    arrival (arrival on the system clock, s).  It runs under SCHED_FIFO
    where allowed, as a controller would (setpoint_process.request_realtime):
    the delays are then the node's and the middleware's, not the wait of a
    normal process for a core on a busy machine.
    """
    os.environ.update(isolated_env(domain))
    from pickplace_ros.setpoint_process import request_realtime
    request_realtime()  # before rclpy: its threads inherit it
    # The recorder keeps every message (some 15 objects each): a full collection over them
    # took ~35 ms, a delay of its own at 1 kHz.  Nothing it keeps is cyclic.
    gc.disable()
    from pickplace_ros.client import PlannerClient

    with PlannerClient(domain, name='pickplace_bench_recorder') as client:
        recorder = client.record_setpoints(timeout=30.0)
        offset = time.time() - time.monotonic()
        print('ready', flush=True)
        if not recorder.wait_for_count(1, timeout):
            return 1
        recorder.wait_until_quiet(1.0, timeout=timeout)
        rec = recorder.arrays()
        recorder.close()
    np.savez(out, t=rec['t'], stamp=rec['stamp'], sent=rec.get('sent', np.zeros(0)),
             arrival=np.asarray(rec['arrival']) + offset)
    return 0


def _start_recorder(domain, out):
    """Start record_main in a child process and wait for its 'ready'; return the Popen."""
    proc = subprocess.Popen(
        [sys.executable, os.path.abspath(__file__), '--record', out, '--domain', str(domain)],
        env=isolated_env(domain), stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    if line.strip() != 'ready':
        proc.kill()
        proc.wait(5.0)
        raise RuntimeError(f'setpoint recorder did not start: {line!r}')
    return proc


def node_lateness(session, seen, timeout=10.0):
    """
    Return (median, p99, max) s of the node's next 'stream finished' line after seen lines.

    session: the PlannerSession whose node's stderr is read; nan if no new
    line came within timeout s.
    """
    deadline = time.monotonic() + timeout
    while True:
        found = LATENESS_LINE.findall(session.process.output()[1])
        if len(found) > seen:
            return tuple(float(x) * 1e-3 for x in found[seen][1:])
        if time.monotonic() > deadline:
            return (float('nan'),) * 3
        time.sleep(0.1)


def _finished_lines(session):
    """Return how many 'stream finished' lines the node has written (0 without a session)."""
    return len(LATENESS_LINE.findall(session.process.output()[1])) if session else 0


def _set_rate(client, rate):
    result = client.set_parameters({'update_rate': float(rate)})['update_rate']
    if not result.successful:
        raise RuntimeError(f'update_rate {rate}: {result.reason}')


def _recorded(domain, run_stream, timeout):
    """
    Record the node's setpoints in a child process while run_stream() runs; return both.

    run_stream() starts the stream and returns what it wants returned; the
    recording ends when the setpoints have stopped for 1 s.  Returns
    (run_stream's result, the recorded arrays t, stamp, sent, arrival).
    """
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'stream.npz')
        proc = _start_recorder(domain, out)
        try:
            result = run_stream()
            proc.wait(timeout)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(5.0)
        if proc.returncode != 0:
            raise RuntimeError(f'setpoint recorder failed (exit status {proc.returncode})')
        with np.load(out) as data:
            return result, {key: data[key] for key in data.files}


def stream(client, domain, rate, path=STREAM_PATH, radii=STREAM_RADII, session=None):
    """
    Execute one plan at update_rate = rate (Hz) and record its stream; return a dict.

    The setpoints are recorded by a child process (record_main) of their
    own, so that this process's handling of the service response does not
    delay them. Keys: rate, expected and received (setpoints), missing,
    repeated, out_of_order (counts), gap (median, p99, max inter-arrival,
    s), delay (median, p99, max of arrival - (header.stamp +
    time_from_start), s), publish (the same for publication time - setpoint
    time, s, from the middleware's source timestamps), pub_gap (median, p99,
    max of the intervals between publication times, s), drift (see
    _drift, s), motion (s), gaps (all inter-arrival times, s, for the
    histogram), lateness (median, p99, max of the node's own publication
    lateness, s: nan without session, the PlannerSession of the node).
    """
    _set_rate(client, rate)
    seen = _finished_lines(session)

    def run_stream():
        response = client.plan(make_request(path, radii, execute=True), timeout=30.0)
        if not response.success:
            raise RuntimeError(f'plan_path failed: {response.message}')
        return response

    response, rec = _recorded(domain, run_stream, 120.0)
    lateness = node_lateness(session, seen) if session else (float('nan'),) * 3
    expected = messages.trajectory_to_arrays(response.trajectory)['t']
    t = rec['t']
    arrival = rec['arrival']
    want = np.round(expected * 1e9).astype(np.int64)
    got = np.round(t * 1e9).astype(np.int64)
    setpoint_time = rec['stamp'] + t
    sent = rec['sent']
    valid = sent.size == t.size and np.all(sent > 0)
    publish = sent - setpoint_time if valid else []
    pub_gaps = np.diff(sent)[:-1] if valid else []
    gaps = np.diff(arrival)
    return {
        'rate': rate, 'expected': len(want), 'received': len(got),
        'missing': len(np.setdiff1d(want, got)), 'repeated': len(got) - len(np.unique(got)),
        'out_of_order': int(np.sum(np.diff(got) <= 0)),
        'gap': _percentiles(gaps[:-1]), 'delay': _percentiles(arrival - setpoint_time),
        'publish': _percentiles(publish), 'pub_gap': _percentiles(pub_gaps),
        'drift': _drift(arrival - setpoint_time),
        'motion': response.motion_time, 'gaps': gaps[:-1],
        't': t, 'delays': arrival - setpoint_time,
        'publish_lags': publish if len(publish) else np.full(t.size, np.nan),
        'lateness': lateness,
        'stalls': stalls(t, publish, rate) if valid else [],
    }


def stalls(t, lags, rate):
    """
    Return [(time s, lag s)] of the stalls of a stream: where a run of late setpoints starts.

    t (K,): the setpoints' times from the stream's start, s; lags (K,): their
    publication lag (source timestamp - setpoint time, s; nan unknown); a
    setpoint is late when published STALL_PERIODS periods after its time or
    later; a run of late ones is one stall, placed at its first setpoint.
    """
    late = np.asarray(lags) >= STALL_PERIODS / rate
    first = late & ~np.concatenate([[False], late[:-1]])
    return [(float(a), float(b)) for a, b in zip(np.asarray(t)[first], np.asarray(lags)[first])]


def stall_summary(streams):
    """Return a Markdown line: the stalls of all streams, how often, where, how long."""
    found = [s for r in streams for s in r.get('stalls', [])]
    count = sum(r['received'] for r in streams)
    early = sum(t < STALL_EARLY for t, _ in found)
    worst = max((lag for _, lag in found), default=float('nan'))
    return (f'Stalls (a setpoint published {STALL_PERIODS:g} periods late or more): '
            f'{len(found)} in {count} setpoints of {len(streams)} streams, {early} of them in '
            f'the first {STALL_EARLY:g} s of a stream; the worst {worst * 1e3:.1f} ms late.')


def _once_in_order(t, rate):
    """Return True if the stream's times (K,) s are k / rate for k = 0, 1, ... then the end."""
    k = np.round(np.asarray(t[:-1]) * rate).astype(np.int64)
    return bool(len(t) > 1 and k[0] == 0 and np.all(np.diff(k) == 1)
                and np.allclose(t[:-1], k / rate, rtol=0.0, atol=1e-9) and t[-1] > t[-2])


def busy_plan_path(n=BUSY_WAYPOINTS, seed=13):
    """Return (waypoints (n, 3) m, radii (n,) m): a random walk of 2-4 mm steps, stops at each."""
    return walk(n, 3, 0.002, 0.004, np.random.default_rng(seed)), np.zeros(n)


def stream_while_planning(client, domain, session, rate=BUSY_RATE, waypoints=BUSY_WAYPOINTS):
    """
    Stream at rate Hz while the node answers a plan-only call of waypoints; return a dict.

    The stream (the loop of STREAM_PATH, 8 times: about 45 s) starts; then
    update_rate is set to BUSY_PLAN_RATE (the running stream keeps its
    rate) and the plan-only call is made; when it has been answered, ~/stop
    ends the stream.  Keys: rate, waypoints, points (setpoints in the
    answer), call (its round trip, s), once_in_order (bool: every k once,
    in order, then the rest), during (setpoints due while the call ran),
    delay_max (their largest arrival delay, s), lateness (the node's
    median, p99, max publication lateness over the whole stream, s), load.
    """
    _set_rate(client, rate)
    seen = _finished_lines(session)
    loop = np.vstack([STREAM_PATH[:-1] + [0.0, 0.0, 0.5 * i] for i in range(8)]
                     + [STREAM_PATH[-1:] + [0.0, 0.0, 3.5]])
    loop_radii = np.r_[0.0, np.full(len(loop) - 2, 0.1), 0.0]
    pts, radii = busy_plan_path(waypoints)
    big_request = make_request(pts, radii)
    timing = {}

    def run_stream():
        started = client.plan(make_request(loop, loop_radii, execute=True), timeout=30.0)
        if not started.success:
            raise RuntimeError(f'plan_path failed: {started.message}')
        _set_rate(client, BUSY_PLAN_RATE)
        timing['start'] = time.time()
        answer = client.plan(big_request, timeout=600.0)
        timing['end'] = time.time()
        if not answer.success:
            raise RuntimeError(f'plan_path ({waypoints} waypoints) failed: {answer.message}')
        client.stop()
        return answer

    answer, rec = _recorded(domain, run_stream, 900.0)
    lateness = node_lateness(session, seen)
    calls = PUBLISH_CALL.findall(session.process.output()[1])
    due = rec['stamp'] + rec['t']
    during = (due >= timing['start']) & (due <= timing['end'])
    delays = rec['arrival'] - due
    return {'rate': rate, 'waypoints': waypoints, 'points': len(answer.trajectory.points),
            'call': timing['end'] - timing['start'],
            'once_in_order': _once_in_order(rec['t'], rate),
            'during': int(np.sum(during)),
            'delay_max': float(np.max(delays[during])) if np.any(during) else float('nan'),
            'lateness': lateness, 'load': os.getloadavg()[0],
            'in_publish': float(calls[-1]) * 1e-3 if calls else float('nan')}


def busy_table(rows):
    """Return the stream_while_planning rows (a list, or one row) as Markdown lines (ms)."""
    lines = [
        '| stream [Hz] | plan-only call | setpoints in its answer | call [s] | load '
        '| setpoints due during the call | every k once, in order | node lateness median / '
        'p99 / max [ms] | largest arrival delay during the call [ms] '
        f'| none later than {BUSY_TARGET * 1e3:g} ms at the node |',
        '|---:|---|---:|---:|---:|---:|---|---|---:|---|']
    for row in [rows] if isinstance(rows, dict) else rows:
        median, p99, worst = (x * 1e3 for x in row['lateness'])
        ok = row['once_in_order'] and worst <= BUSY_TARGET * 1e3
        lines.append(
            f'| {row["rate"]:g} | {row["waypoints"]:,} waypoints at {BUSY_PLAN_RATE:g} Hz '
            f'| {row["points"]} | {row["call"]:.2f} | {row["load"]:.1f} | {row["during"]} '
            f'| {"yes" if row["once_in_order"] else "no"} '
            f'| {median:.3f} / {p99:.3f} / {worst:.3f} '
            f'| {row["delay_max"] * 1e3:.3f} | {"yes" if ok else "no"} |')
    return lines


def keeps_up(row):
    """
    Return (ok, reason) for one stream row: does the stream hold its rate.

    It does when every setpoint arrives once and in order, the median
    inter-arrival is within 10 % of the period, and the delay does not build
    up over the motion: the median delay of the last tenth of the setpoints
    exceeds that of the first tenth by less than one period.
    """
    period = 1.0 / row['rate']
    if row['missing'] or row['repeated'] or row['out_of_order']:
        return False, 'setpoints missing, repeated or out of order'
    if abs(row['gap'][0] - period) > 0.1 * period:
        return False, f'median inter-arrival {row["gap"][0] * 1e3:.3f} ms'
    if row['drift'] >= period:
        return False, f'delay builds up by {row["drift"] * 1e3:.2f} ms'
    return True, 'yes'


def on_time(row):
    """Return True if 99 % of the row's setpoints arrive less than one period after their time."""
    return row['delay'][1] < 1.0 / row['rate']


def published_on_time(row):
    """Return True if the node published 99 % of the setpoints less than one period late."""
    return row['publish'][1] < 1.0 / row['rate']


def punctual(row):
    """Return True if the node's own publication lateness p99 is at most LATENESS_TARGET."""
    return row.get('lateness', [np.nan] * 3)[1] <= LATENESS_TARGET


def _drift(delays):
    """Return the median of the last tenth of delays minus that of the first tenth (s)."""
    delays = np.asarray(delays, float)
    k = max(delays.size // 10, 1)
    if delays.size < 2:
        return 0.0
    return float(np.median(delays[-k:]) - np.median(delays[:k]))


def stream_runs(session, domain, rates, repeats, progress=print):
    """Stream repeats times at each of rates (Hz) from session's node; return the rows."""
    streams = []
    for rate in rates:
        for run_number in range(1, repeats + 1):
            row = stream(session.client, domain, rate, session=session)
            row['run'] = run_number
            row['load'] = os.getloadavg()[0]
            streams.append(row)
            progress(f'  node: stream {rate:6.0f} Hz run {run_number}: '
                     f'{row["received"]}/{row["expected"]} setpoints, '
                     f'missing {row["missing"]}, repeated {row["repeated"]}, '
                     f'gap p99 {row["gap"][1] * 1e3:.3f} ms, '
                     f'delay p99 {row["delay"][1] * 1e3:.3f} ms, '
                     f'node lateness p99 {row["lateness"][1] * 1e3:.3f} ms, '
                     f'max {row["lateness"][2] * 1e3:.3f} ms; {_stall_text(row)}')
    return streams


def _stall_text(row):
    """Return the stalls of a stream row as text: how many, when (s) and how late (ms)."""
    found = row.get('stalls', [])
    return (f'{len(found)} stalls (>= {STALL_PERIODS:g} periods late)'
            + (': ' + ', '.join(f'{lag * 1e3:.1f} ms at {t:.3f} s' for t, lag in found)
               if found else ''))


def busy_run(session, domain, progress=print):
    """Measure stream_while_planning on session's node; return its row."""
    progress(f'  node: stream at {BUSY_RATE:g} Hz while a {BUSY_WAYPOINTS:,}-waypoint plan-only '
             'call is answered ...')
    row = stream_while_planning(session.client, domain, session)
    progress(f'  node: the call took {row["call"]:.2f} s ({row["points"]} setpoints); node '
             f'lateness max {row["lateness"][2] * 1e3:.3f} ms (longest publish() '
             f'{row["in_publish"] * 1e3:.3f} ms), arrival delay max '
             f'{row["delay_max"] * 1e3:.3f} ms')
    return row


def _session(progress):
    """Start the node on a domain of its own, localhost only; return (session, domain)."""
    domain = pick_domain_id()
    # This process's own participant must also stay on localhost and on that domain.
    os.environ.update(isolated_env(domain))
    progress(f'  node: starting pickplace_planner (ROS_DOMAIN_ID={domain}, localhost only)')
    return PlannerSession(domain, name='pickplace_bench'), domain


def run(round_trip_calls=100, rates=RATES, repeats=3, progress=print, busy=None):
    """
    Start the node, run the benchmarks, stop it; return (round trips, their stages, streams).

    Each rate is streamed repeats times, one after the other (rows keep
    their 'run' number, 1-based), since one run on a shared machine can
    catch a load spike from outside.  busy: a list to append the
    stream_while_planning row to (None: not measured).
    """
    session, domain = _session(progress)
    with session:
        client = session.client
        client.set_parameters({'update_rate': 100.0})
        trips, stages = round_trips(client, calls=round_trip_calls, progress=progress)
        streams = stream_runs(session, domain, rates, repeats, progress)
        if busy is not None:
            busy.append(busy_run(session, domain, progress))
        status = session.close(timeout=CLOSE_TIMEOUT)
    progress(f'  node: stopped (exit status {status})')
    return trips, stages, streams


def run_streams(rates=STREAM_ONLY_RATES, repeats=3, progress=print, busy_repeats=1):
    """Start the node, measure only its stream (rates, then the busy node); return both."""
    session, domain = _session(progress)
    with session:
        streams = stream_runs(session, domain, rates, repeats, progress)
        busy = [busy_run(session, domain, progress) for _ in range(busy_repeats)]
        close_timed(session, progress)
    return streams, busy


def close_timed(session, progress=print):
    """End session's node (SIGINT) and report how long it took to exit; return its status."""
    start = time.perf_counter()
    status = session.close(timeout=CLOSE_TIMEOUT)
    progress(f'  node: stopped (exit status {status}) in {time.perf_counter() - start:.2f} s')
    return status


def round_trip_table(trips, stages):
    """Return the round-trip table (both lists of round_trips) as Markdown lines, times in ms."""
    lines = ['| waypoints (path) | calls | setpoints in response | median [ms] | p99 [ms] '
             '| max [ms] | node planning + sampling, median [ms] | response size [kB] | '
             + ' | '.join(f'{k} [ms]' for k in STAGES) + ' | sum of the stages [ms] |',
             '|---|' + '---:|' * (8 + len(STAGES))]
    for r, st in zip(trips, stages):
        lines.append(f'| {r["waypoints"]} ({r["path"]}) | {r["calls"]} | {r["points"]} | '
                     f'{r["median"] * 1e3:.2f} | {r["p99"] * 1e3:.2f} | {r["max"] * 1e3:.2f} | '
                     f'{r["planning_median"] * 1e3:.2f} | {st["bytes"] / 1e3:.0f} | '
                     + ' | '.join(f'{st[k] * 1e3:.2f}' for k in STAGES)
                     + f' | {sum(st[k] for k in STAGES) * 1e3:.2f} |')
    if trips:
        lines += ['', f'Small-request round trip (get_parameters, the floor) in the same run: '
                  f'median {trips[0]["floor"] * 1e3:.2f} ms.']
    return lines


def stream_table(streams):
    """Return the stream table as Markdown lines (times in ms)."""
    lines = ['| rate [Hz] | run | load | setpoints | missing | repeated | inter-arrival median / '
             'p99 / max [ms] | publication interval median / p99 / max [ms] | delay median / '
             'p99 / max [ms] | publication lag median / p99 / max [ms] | node lateness median '
             '/ p99 / max [ms] | delay build-up [ms] | holds the rate | p99 delay < 1 period |',
             '|---:|---:|---:|---:|---:|---:|---|---|---|---|---|---:|---|---|']

    def triple(x):
        return ' / '.join(f'{v * 1e3:.3f}' for v in x)

    for r in streams:
        ok, reason = keeps_up(r)
        lines.append(f'| {r["rate"]:g} | {r.get("run", 1)} | {r.get("load", float("nan")):.1f} | '
                     f'{r["received"]}/{r["expected"]} | {r["missing"]} | {r["repeated"]} | '
                     f'{triple(r["gap"])} | {triple(r["pub_gap"])} | {triple(r["delay"])} | '
                     f'{triple(r["publish"])} | {triple(r.get("lateness", [np.nan] * 3))} | '
                     f'{r["drift"] * 1e3:.3f} | {reason} | {"yes" if on_time(r) else "no"} |')
    return lines


def _hz(rates):
    """Return rates (Hz) as text: '250', '250 and 1000', '100, 250 and 1000'."""
    names = [f'{r:g}' for r in rates]
    return names[0] if len(names) == 1 else ', '.join(names[:-1]) + ' and ' + names[-1]


def stream_verdict(streams):
    """
    Return Markdown lines saying, per rate, in how many runs it kept up and was on time.

    The last line says up to which rate the stream holds its rate (in most
    runs), at which rates the p99 delay reaches one period (in most runs),
    and whether the node published late there too or the lateness came at
    the receiving end.
    """
    rates = sorted({r['rate'] for r in streams})
    lines, slipped, late, node_late = [], [], [], []
    for rate in rates:
        sel = [r for r in streams if r['rate'] == rate]
        held = sum(keeps_up(r)[0] for r in sel)
        timely = sum(on_time(r) for r in sel)
        published = sum(published_on_time(r) for r in sel)
        lines.append(f'- {rate:g} Hz: holds the rate in {held}/{len(sel)} runs; p99 delay below '
                     f'one period ({1e3 / rate:g} ms) in {timely}/{len(sel)} runs (worst p99 '
                     f'{max(r["delay"][1] for r in sel) * 1e3:.2f} ms); published with a p99 '
                     f'lag below one period in {published}/{len(sel)} runs; node-side '
                     f'publication lateness p99 at most {LATENESS_TARGET * 1e3:g} ms in '
                     f'{sum(punctual(r) for r in sel)}/{len(sel)} runs (worst p99 '
                     f'{max(r.get("lateness", [np.nan] * 3)[1] for r in sel) * 1e3:.3f} ms).')
        if 2 * held < len(sel):
            slipped.append(rate)
        if 2 * timely < len(sel):
            late.append(rate)
            if 2 * published < len(sel):
                node_late.append(rate)
    if not slipped:
        summary = (f'The stream holds its rate in most runs at every rate measured, up to '
                   f'{rates[-1]:g} Hz: every setpoint arrives once and in order, with no delay '
                   'build-up.')
    else:
        summary = (f'The stream stops holding its rate at {slipped[0]:g} Hz (fails in most runs '
                   f'at {_hz(slipped)} Hz; see the table for why).')
    if not late:
        summary += ' Its p99 delay stays below one period at every rate, in most runs.'
    else:
        summary += (f' The p99 delay is one period or more, in most runs, at {_hz(late)} Hz: '
                    'the setpoints all arrive, but 1 % of them a period late or more.')
        if node_late:
            summary += (f' At {_hz(node_late)} Hz the node itself published them that late '
                        '(its setpoint publisher held up on the shared cores).')
        rest = [r for r in late if r not in node_late]
        if rest:
            summary += (f' At {_hz(rest)} Hz the node published them on time, so the lateness '
                        'came at the receiving Python process.')
    return lines + ['', summary]


def plot(streams, filename):
    """Plot the inter-arrival histogram of each rate (in periods) into filename (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rates = sorted({r['rate'] for r in streams})
    fig, axes = plt.subplots(1, len(rates), figsize=(3.2 * len(rates), 3.0), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        period = 1.0 / rate
        sel = [r for r in streams if r['rate'] == rate]
        gaps = np.concatenate([np.asarray(r['gaps']) for r in sel]) / period
        ax.hist(np.clip(gaps, 0.0, 3.0), bins=60, range=(0.0, 3.0), color='tab:blue')
        ax.set_yscale('log')
        ax.set_title(f'{rate:g} Hz (period {period * 1e3:g} ms), {len(sel)} runs', fontsize=9)
        ax.set_xlabel('inter-arrival / period (clipped at 3)', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel('setpoints')
    fig.suptitle('Setpoint inter-arrival times at the subscriber', fontsize=10)
    fig.tight_layout()
    fig.savefig(filename, dpi=80)
    plt.close(fig)


def main(argv=None):
    """Run the node benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--calls', type=int, default=100)
    parser.add_argument('--repeats', type=int, default=3, help='streams per rate')
    parser.add_argument('--plot', default='')
    parser.add_argument('--round-trips-only', action='store_true',
                        help='only the plan-only round trips and their stages, no stream')
    parser.add_argument('--stream-only', action='store_true',
                        help='only the stream: 500 and 1000 Hz, then during a large call')
    parser.add_argument('--busy-only', action='store_true',
                        help='only the stream during a large call, --repeats times')
    parser.add_argument('--record', default='', help=argparse.SUPPRESS)
    parser.add_argument('--domain', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.record:
        return record_main(args.domain, args.record)
    if args.busy_only:
        _, busy = run_streams(rates=(), busy_repeats=args.repeats)
        print('\n'.join(busy_table(busy)))
        return busy
    if args.stream_only:
        streams, busy = run_streams(repeats=args.repeats)
        print('\n'.join(stream_table(streams)))
        print('\n'.join(stream_verdict(streams)))
        print(stall_summary(streams))
        print('\n'.join(busy_table(busy)))
        return streams, busy
    rates = () if args.round_trips_only else RATES
    trips, stages, streams = run(args.calls, rates=rates, repeats=args.repeats)
    print('\n'.join(round_trip_table(trips, stages)))
    if not streams:
        return trips, streams
    print('\n'.join(stream_table(streams)))
    print('\n'.join(stream_verdict(streams)))
    if args.plot:
        plot(streams, args.plot)
    return trips, streams


if __name__ == '__main__':
    status = main()
    sys.exit(status if isinstance(status, int) else 0)
