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
Reliability of a real node process: fuzzed requests, a stop at cruise, load (issue 5).

The fixed battery of malformed requests is in test_node_service.py, busy,
late-joiner, mid-stream-parameter and stop checks in test_node_stream.py,
signals in test_node_shutdown.py.  Here:

- hypothesis builds random PlanPath requests (any lengths, NaN / inf / huge
  / negative values, random strings): the node answers every one and lives;
- a stop at cruise on a straight line, checked on the streamed setpoints
  (finite differences, limits, rest, and as fast as the limits allow);
- load: sequential plan-only calls (the node's resident memory), concurrent
  clients (every response matches its own request), a 250 Hz stream under
  that load and under a large plan (no setpoint lost or repeated).

The short versions run in ``make test``; ``pytest -m soak`` runs the full
sizes of issue 5.  Figures (memory, times, lateness) are printed with a
``reliability:`` prefix (``-s`` shows them); no test asserts a wall-clock time.
"""

import math
import threading
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pickplace_interfaces.srv import PlanPath
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.client import PlannerClient
import pytest
from streamcheck import check_sequence
from streamcheck import check_taylor

IDENTITY = (0.0, 0.0, 0.0, 1.0)
#: A good request, asked after faults to show the node still serves.
GOOD = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.1]])
SPECIAL = [math.nan, math.inf, -math.inf, 1e12, -1e12, 1e300, -1e300, 0.0, -0.0, 5e-324,
           1e-300, 1e6, -1e6]
#: Fuzzed requests answered so far in this session: planned and refused.
FUZZ = {'planned': 0, 'refused': 0}


def rss_kb(pid):
    """Return the resident set size (VmRSS) of process pid in kB, from /proc."""
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise RuntimeError(f'no VmRSS for pid {pid}')


def report(text):
    """Print one figure for docs/reliability.md (shown with pytest -s)."""
    print(f'reliability: {text}', flush=True)


@pytest.fixture
def rate_250(client):
    """Stream at 250 Hz for one test, then back to 100 Hz."""
    assert client.set_parameters({'update_rate': 250.0})['update_rate'].successful
    yield 250.0
    assert client.set_parameters({'update_rate': 100.0})['update_rate'].successful


def assert_serving(client, session):
    """Assert the node process lives and plans a good request."""
    assert session.process.alive(), session.process.output()[1][-2000:]
    good = client.plan(make_request(GOOD, [0.0, 0.05, 0.0]))
    assert good.success, good.message


# ------------------------------------------------------------------ fuzz

def _values(draw, plausible, low=-1.0, high=1.0):
    """Return a float strategy: within [low, high] when plausible, else anything at all."""
    if plausible:
        return st.floats(low, high)
    return st.one_of(st.floats(-2.0, 2.0), st.sampled_from(SPECIAL),
                     st.floats(allow_nan=True, allow_infinity=True))


def _text(plausible, choices):
    return st.sampled_from(choices) if plausible else st.one_of(
        st.sampled_from(choices), st.text(max_size=30))


@st.composite
def requests(draw):
    """
    Random PlanPath requests: plausible ones and every kind of garbage.

    Each part (positions, orientations, radii, angles, strings) is drawn
    plausible or wild on its own, so that the requests range from good plans
    through one bad field to nothing but garbage.
    """
    n = draw(st.integers(0, 25))
    wild = st.sampled_from([False, False, False, True])
    value = _values(draw, not draw(wild))
    positions = np.array(draw(st.lists(st.tuples(value, value, value), min_size=n, max_size=n)),
                         dtype=float).reshape(n, 3)
    orientation = IDENTITY
    if n and draw(st.booleans()):
        value = _values(draw, not draw(wild))
        orientation = np.array(draw(st.lists(st.tuples(value, value, value, value),
                                             min_size=n, max_size=n)), dtype=float)
    per_pose = []
    for high in (0.2, 1.0):
        plausible = not draw(wild)
        length = draw(st.sampled_from([0, n]) if plausible else st.integers(0, 30))
        per_pose.append(draw(st.lists(_values(draw, plausible, 0.0, high),
                                      min_size=length, max_size=length)))
    plausible = not draw(wild)
    frames = draw(st.none() if plausible else st.one_of(
        st.none(), st.lists(_text(False, ['', 'world', 'map']), min_size=n, max_size=n)))
    request = make_request(positions, (), orientation=orientation, pose_frame_ids=frames,
                           frame_id=draw(_text(plausible, ['', 'world'])),
                           blend_mode=draw(_text(not draw(wild), ['', 'fast', 'normal', 'special',
                                                                  'stop'])))
    request.blend_radii, request.blend_angles = per_pose
    return request


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(request=requests())
def test_fuzzed_requests_are_answered(client, session, request):
    """Whatever the request, the node answers it (a plan or a reason) and keeps running."""
    response = client.plan(request, timeout=30.0)
    assert isinstance(response, PlanPath.Response)
    FUZZ['planned' if response.success else 'refused'] += 1
    if response.success:
        arr = messages.trajectory_to_arrays(response.trajectory)
        assert len(arr['t']) >= 2 and np.isfinite(arr['position']).all()
        assert arr['t'][-1] == pytest.approx(response.motion_time, abs=1e-9)
    else:
        assert response.message and not response.trajectory.points
        assert 'internal error' not in response.message, response.message
    assert session.process.alive()


def test_serving_after_the_fuzz(client, session):
    """After the fuzzed requests the node still plans a good request."""
    assert_serving(client, session)
    report(f'fuzz: {sum(FUZZ.values())} random requests answered ({FUZZ["planned"]} planned, '
           f'{FUZZ["refused"]} refused with a reason, no internal error), node alive')


# ------------------------------------------------------------------ stop

def test_stop_at_cruise_is_as_fast_as_the_limits(client, recorder, limits, rate_250):
    """
    A stop at cruise on a line: on the path, C2 within the limits, at rest, as fast as allowed.

    Checked on the received setpoints: Taylor bounds with |jerk| <= jmax on
    the differences of p and v, the limits, and the closed-form fastest
    jerk-limited stop from 1 m/s (v / A + A / J = 0.3 s, peak deceleration A).
    """
    vmax, amax, jmax = limits
    line = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    first = client.plan(make_request(line, [0.0, 0.0], execute=True))
    assert first.success, first.message
    assert recorder.wait_for_count(250, 10.0), 'the stream runs for 1 s'
    stopped = client.stop()
    assert stopped.success, stopped.message
    # The answer says how it stops and where: on the path, or off it by how much.
    assert 'at rest at (' in stopped.message
    assert 'along the planned path' in stopped.message or 'm off the planned' in stopped.message
    recorder.wait_until_quiet(0.5, timeout=first.motion_time + 10.0)
    rec = recorder.arrays()
    stamp = messages.duration_from_msg(first.trajectory.header.stamp)
    k = check_sequence(rec, rate_250, stamp)  # every k once, in order, at rest at the end
    assert k[0] == 0
    t, p, v, a = rec['t'], rec['position'], rec['velocity'], rec['acceleration']
    assert t[-1] < first.motion_time - 0.5, 'stopped well before the place'
    # On the line, moving forward only, within the limits; C2 with |jerk| <= jmax.
    np.testing.assert_array_equal(p[:, 1:], 0.0)
    assert np.all(np.diff(p[:, 0]) >= 0.0)
    check_taylor(t, p, v, a, vmax, amax, jmax)
    assert not np.any(v[-1]) and not np.any(a[-1])
    # As fast as the limits allow: braking from cruise takes v/A + A/J, reaching -A.
    cruise = np.flatnonzero(v[:, 0] >= vmax[0] * (1 - 1e-9))
    braking = t[-1] - t[cruise[-1]]
    ideal = vmax[0] / amax[0] + amax[0] / jmax[0]
    assert ideal - 1e-6 <= braking <= ideal * 1.003 + 1.0 / rate_250
    assert -a[:, 0].min() == pytest.approx(amax[0], rel=3e-3)
    report(f'stop at cruise: braking {braking:.4f} s (closed form {ideal:.4f} s), peak '
           f'deceleration {-a[:, 0].min():.4f} m/s^2, {len(t)} setpoints, none lost')


def test_stop_without_a_braking_start_still_stops(client, recorder, limits):
    """
    On a densely blended path (all pieces at a jerk limit) stop still stops, within the limits.

    No time-scaling of such a path keeps the jerk limit (see planner/stopping.py): the
    stop brakes every axis by its own jerk-limited profile instead (planner/braking.py).
    Before, it answered success: false and the stream ran on to the place.  Checked on
    the received setpoints: every k once, at rest at the end, well before the place,
    velocity and acceleration within the limits, and the jerk of the differences.
    """
    vmax, amax, jmax = limits
    first = client.plan(make_request(helix(60), (), execute=True))
    assert first.success, first.message
    assert recorder.wait_for_count(50, 10.0)
    stopped = client.stop(timeout=30.0)
    assert stopped.success, stopped.message
    recorder.wait_until_quiet(0.5, timeout=first.motion_time + 10.0)
    rec = recorder.arrays()
    stamp = messages.duration_from_msg(first.trajectory.header.stamp)
    check_sequence(rec, 100.0, stamp)  # every k once, in order, at rest at the end
    t, v, a = rec['t'], rec['velocity'], rec['acceleration']
    assert t[-1] < first.motion_time - 0.2, 'stopped well before the place'
    assert np.all(np.abs(v) <= vmax * (1 + 1e-9)) and np.all(np.abs(a) <= amax * (1 + 1e-9))
    dt = np.diff(t)[:, None]
    assert np.all(np.abs(np.diff(a, axis=0)) / dt <= jmax * (1 + 2e-9 / dt + 1e-9))


# ------------------------------------------------------------------ load

def path20(seed):
    """Return a random 20-waypoint path (m) of its own seed: its ends identify it."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.3, 0.3, size=(20, 3))


def check_answer(response, path, rate):
    """Assert a plan-only response is a good plan of this very path."""
    assert response.success, response.message
    arr = messages.trajectory_to_arrays(response.trajectory)
    np.testing.assert_allclose(arr['position'][0], path[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(arr['position'][-1], path[-1], rtol=0, atol=1e-12)
    assert arr['t'][-1] == pytest.approx(response.motion_time, abs=1e-9)
    assert len(arr['t']) == math.floor(response.motion_time * rate - 1e-9) + 2


def sequential(client, session, calls, rate, warmup=20):
    """
    Make calls plan-only calls of 20 waypoints at rate Hz; return (rss before, after kB, s).

    The update_rate is put back to 100 Hz afterwards.
    """
    assert client.set_parameters({'update_rate': rate})['update_rate'].successful
    try:
        for i in range(warmup):
            check_answer(client.plan(make_request(path20(i))), path20(i), rate)
        before = rss_kb(session.process.pid)
        start = time.perf_counter()
        for i in range(calls):
            seed = 10_000 + i
            check_answer(client.plan(make_request(path20(seed))), path20(seed), rate)
        elapsed = time.perf_counter() - start
        return before, rss_kb(session.process.pid), elapsed
    finally:
        assert client.set_parameters({'update_rate': 100.0})['update_rate'].successful


def concurrent(ros_domain_id, clients, calls, rate, while_running=None):
    """
    Run clients PlannerClients in threads, calls plan-only calls each, own random paths.

    Returns (answered count, errors list, seconds).  while_running(busy) is
    called (in this thread) once every client is up and calling; busy()
    tells whether any client is still calling.
    """
    planners = [PlannerClient(ros_domain_id, name=f'load_{i}') for i in range(clients)]
    errors, answered = [], []
    lock = threading.Lock()
    go = threading.Barrier(clients + 1)

    def work(index, planner):
        go.wait()
        for j in range(calls):
            seed = 100_000 * (index + 1) + j
            try:
                check_answer(planner.plan(make_request(path20(seed)), timeout=60.0),
                             path20(seed), rate)
                with lock:
                    answered.append((index, j))
            except Exception as exc:  # noqa: B902 (collected and asserted on below)
                with lock:
                    errors.append(f'client {index} call {j}: {type(exc).__name__}: {exc}')

    try:
        for planner in planners:
            planner.wait_for_planner(30.0)
        threads = [threading.Thread(target=work, args=(i, p)) for i, p in enumerate(planners)]
        for thread in threads:
            thread.start()
        go.wait()
        start = time.perf_counter()
        if while_running is not None:
            while_running(lambda: any(thread.is_alive() for thread in threads))
        for thread in threads:
            thread.join(600.0)
        elapsed = time.perf_counter() - start
    finally:
        for planner in planners:
            planner.close()
    return len(answered), errors, elapsed


def long_loop(seconds):
    """Return (waypoints, radii) of a 3-D loop repeated to about seconds of motion."""
    square = np.array([[0.8, 0.0, 0.0], [0.8, 0.8, 0.1], [0.0, 0.8, 0.1], [0.0, 0.0, 0.0]])
    laps = max(1, int(math.ceil(seconds / 4.4)))
    points = np.vstack([[[0.0, 0.0, 0.0]]] + [square] * laps)
    radii = np.full(len(points), 0.1)
    radii[0] = radii[-1] = 0.0
    return points, radii


def start_stream(client, seconds):
    """Execute a long loop; return its response."""
    points, radii = long_loop(seconds)
    response = client.plan(make_request(points, radii, execute=True))
    assert response.success, response.message
    return response


def check_whole_stream(recorder, response, rate):
    """Wait for a stream's end; assert every setpoint arrived once, in order, as planned."""
    count = len(response.trajectory.points)
    recorder.wait_for_count(count, response.motion_time + 60.0)
    recorder.wait_until_quiet(0.3)
    rec = recorder.arrays()
    k = np.round(rec['t'][:-1] * rate).astype(int)  # the last one is at the end time
    gaps = [(int(k[i]), int(k[i + 1])) for i in np.flatnonzero(np.diff(k) != 1)]
    assert len(rec['t']) == count and not gaps, \
        f'{len(rec["t"])} of {count} setpoints arrived; k jumps {gaps[:10]}, last k {k[-1:]}'
    want = messages.trajectory_to_arrays(response.trajectory)
    stamp = messages.duration_from_msg(response.trajectory.header.stamp)
    k = check_sequence(rec, rate, stamp)
    assert k[0] == 0 and len(rec['t']) == count, 'none lost, none repeated'
    for key in ('t', 'position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(rec[key], want[key])
    # How late each setpoint was published (node clock): reported, not asserted.
    late = rec['sent'] - (stamp + rec['t'])
    return count, float(np.max(late)), float(np.percentile(late, 99))


def run_sequential(client, session, calls, rate):
    before, after, elapsed = sequential(client, session, calls, rate)
    growth = (after - before) / before
    report(f'{calls} sequential plan-only calls of 20 waypoints at {rate:g} Hz: all correct, '
           f'RSS {before} -> {after} kB ({100 * growth:+.2f} %), {elapsed:.1f} s')
    assert growth < 0.10


def run_concurrent_with_stream(ros_domain_id, client, recorder, clients, calls, rate):
    streams = []

    def stream_while(busy):
        # Streams of about 5 s back to back for as long as the load runs, each checked whole.
        while busy() or not streams:
            recorder.clear()
            response = start_stream(client, 5.0)
            streams.append(check_whole_stream(recorder, response, rate))

    answered, errors, elapsed = concurrent(ros_domain_id, clients, calls, rate, stream_while)
    assert not errors, errors[:5]
    assert answered == clients * calls
    count = sum(s[0] for s in streams)
    report(f'{clients} clients x {calls} calls: {answered} answered, each its own, '
           f'{elapsed:.1f} s; meanwhile {len(streams)} streams, {count} setpoints at {rate:g} '
           f'Hz, 0 lost, 0 repeated, latest {1e3 * max(s[1] for s in streams):.1f} ms '
           f'(p99 of the worst stream {1e3 * max(s[2] for s in streams):.1f} ms)')


def helix(n):
    """Return a helix of n waypoints, 5 mm apart, 0.3 m radius (m)."""
    angle = np.arange(n) * 0.005 / 0.3
    return np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(n)])


def run_large_plan_with_stream(client, recorder, n, rate, seconds):
    response = start_stream(client, seconds)
    # The large plan is sampled at 100 Hz (the running stream keeps its 250 Hz).
    assert client.set_parameters({'update_rate': 100.0})['update_rate'].successful
    time.sleep(1.0)
    points = helix(n)
    big, round_trip = client.timed_plan(make_request(points), timeout=300.0)
    check_answer(big, points, 100.0)
    count, late, late99 = check_whole_stream(recorder, response, rate)
    report(f'{n}-waypoint plan answered in {round_trip:.2f} s (planning {big.planning_time:.2f} '
           f's, motion {big.motion_time:.1f} s, {len(big.trajectory.points)} setpoints at 100 Hz) '
           'while '
           f'a {rate:g} Hz stream of {count} setpoints ran: 0 lost, 0 repeated, latest '
           f'{1e3 * late:.1f} ms (p99 {1e3 * late99:.1f} ms)')


def test_sequential_calls_keep_memory(client, session):
    """
    100 plan-only calls of 20 waypoints: each correct, the node's RSS grows < 10 %.

    At 20 Hz (about 230 setpoints a response): the message conversions of 1,100
    setpoints at 100 Hz took most of the suite's time; the soak test keeps 100 Hz.
    """
    run_sequential(client, session, 100, 20.0)


def test_concurrent_clients_while_streaming(ros_domain_id, client, recorder, rate_250):
    """4 clients x 10 calls, each response its own, while a 250 Hz stream loses nothing."""
    run_concurrent_with_stream(ros_domain_id, client, recorder, 4, 10, rate_250)


def test_large_plan_while_streaming(client, recorder, rate_250):
    """A 2,000-waypoint plan is answered while a 250 Hz stream loses nothing."""
    run_large_plan_with_stream(client, recorder, 2000, rate_250, 8.0)


@pytest.mark.soak
def test_soak_sequential_calls_keep_memory(client, session):
    """1,000 plan-only calls of 20 waypoints at 100 Hz: each correct, RSS grows < 10 %."""
    run_sequential(client, session, 1000, 100.0)


@pytest.mark.soak
def test_soak_concurrent_clients_while_streaming(ros_domain_id, client, recorder, rate_250):
    """8 clients x 50 calls, each response its own, while a 250 Hz stream loses nothing."""
    run_concurrent_with_stream(ros_domain_id, client, recorder, 8, 50, rate_250)


@pytest.mark.soak
def test_soak_large_plan_while_streaming(client, recorder, rate_250):
    """A 10,000-waypoint plan is answered while a 250 Hz stream loses nothing."""
    run_large_plan_with_stream(client, recorder, 10_000, rate_250, 20.0)
