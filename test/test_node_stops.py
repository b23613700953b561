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
~/stop through a real node process at random instants over random dense paths (issue 12).

One node streams many short motions at RATE Hz: helices, zig-zags with
2-10 mm between waypoints (every piece near a jerk limit, where no
time-scaling of the plan may exist and the per-axis brake takes over) and
6-D poses along either.  Each is stopped at a seeded random instant and
checked on the setpoints a subscriber received, never on the planner's
bookkeeping:

- every k once, in order, one stamp, the last setpoint at rest, as many
  setpoints as the answer says;
- nothing already published changed: every setpoint up to the answer's
  t_stop (and every one received before the stop was asked for) is the
  response's;
- every axis within its limits, linear and angular, by finite differences
  (streamcheck.check_taylor: Taylor bounds with |jerk| <= J on the
  differences of p and v, and of omega; the angular rates against the
  quaternions' own differences, trajcheck.check_angular_rates);
- the answer's rest position and rest time are the last setpoint's (to the
  digits it prints), and its rest time on the node clock is stamp + t;
- the stream is within the deviation the answer reports of the planned path
  (the response's samples, a polyline: plus its chord error); a stop 'along
  the planned path' of a pose plan also stays in the orientation zones.

CI runs CI_STOPS of the STOPS seeded stops; ``-m soak`` runs the other ones
(the same draws, seeds CI_STOPS..STOPS-1).  Also: a stop during the first
and during the last period, a stop twice, a stop while a plan-only call
plans.  With -s each test prints a line starting with 'reliability:'.
"""

import threading
import time

import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.planner import Limits, rotation
from pickplace_ros.planner.poses import MAX_BLEND_ANGLE
import pytest
from streamcheck import check_publication_gaps, check_sequence, check_taylor
from streamcheck import parse_stop_answer, POSITION_DIGITS, receive_all, TIME_DIGITS
import trajcheck

#: Update rate of the random stops (Hz): many setpoints per stop, short motions.
RATE = 500.0
#: Seeded random stops in all; CI runs the first CI_STOPS, ``-m soak`` the rest.  A stop
#: costs ~3 s here (2-core machine shared with other work): the stream runs in real time to
#: the instant, the node's margin is twice its stop computation (0.1-0.5 s), then braking.
STOPS = 200
CI_STOPS = 24
#: Longest wait for a plan call's answer, s: a machine under load may take long, which is no
#: failure of the stop.
PLAN_TIMEOUT = 60.0
#: The random stops allow SCHEDULING_MISSES gaps too long where a stop acts (see
#: streamcheck.check_publication_gaps): 1 + 1 in 50 stops.
SCHEDULING_MISSES = (1, 50)
#: A stop asked before or at the first setpoint is asked again (a new stream) up to
#: LATE_ASKS times in all when it arrived after the motion's end (under load: the motions
#: are short).
LATE_ASKS = 3
#: The random stops' summary names their SLOWEST stop computations (and their seeds).
SLOWEST = 5
#: ... and their lead over time: min/median/max per LEAD_BLOCK stops in turn.
LEAD_BLOCK = 50


def unit(rng):
    """Return a random unit vector (3,)."""
    x = rng.normal(size=3)
    return x / np.linalg.norm(x)


def dense_path(rng):
    """
    Return (kind, positions (N, 3) m, quaternions (N, 4) or None, blend radii (N,) m or ()).

    kind: 'helix' (radius 2-30 cm, 2-10 mm between waypoints), 'zigzag'
    (2-10 mm steps, alternating sideways by as much) or 'poses' (either,
    the orientation turning about a random axis by up to 0.05 rad per
    waypoint).  Radii: the node's default (clamped to the short segments)
    or random up to 1.5 times the spacing.
    """
    kind = ('helix', 'zigzag', 'poses')[int(rng.integers(3))]
    n = int(rng.integers(16, 41))
    step = rng.uniform(0.002, 0.010)
    shape = kind if kind != 'poses' else ('helix', 'zigzag')[int(rng.integers(2))]
    if shape == 'helix':
        radius = rng.uniform(0.02, 0.3)
        angle = np.arange(n) * step / radius
        pts = np.column_stack([radius * np.cos(angle), radius * np.sin(angle),
                               rng.uniform(-1e-3, 1e-3) * np.arange(n)])
    else:
        ahead = unit(rng)
        side = np.cross(ahead, unit(rng))
        side /= np.linalg.norm(side)
        pts = (np.arange(n)[:, None] * step * ahead
               + (np.arange(n) % 2)[:, None] * step * side)
    pts = pts + rng.uniform(-0.2, 0.2, 3)
    radii = () if rng.uniform() < 0.5 else rng.uniform(0.0, 1.5 * step, n)
    quats = None
    if kind == 'poses':
        axis = unit(rng)
        turn = np.cumsum(rng.uniform(0.0, 0.05, n))
        quats = rotation.exp(turn[:, None] * axis)
    return kind, pts, quats, radii


@pytest.fixture(scope='module')
def config(client):
    """Set update_rate to RATE for the module; return the node's Limits (6 axes)."""
    values = client.get_parameters(['max_velocity', 'max_acceleration', 'max_jerk'])
    assert client.set_parameters({'update_rate': RATE})['update_rate'].successful
    yield Limits(values['max_velocity'], values['max_acceleration'], values['max_jerk'])
    client.set_parameters({'update_rate': 100.0})


def request_of(positions, quats, radii, angles=(), execute=True):
    """Return the PlanPath request of a drawn path (quats None: the identity throughout)."""
    orientation = (0.0, 0.0, 0.0, 1.0) if quats is None else quats
    return make_request(positions, radii, orientation=orientation, blend_angles=angles,
                        execute=execute)


def wait_until(node_seconds):
    """Sleep until the system (node) clock reads node_seconds."""
    left = node_seconds - time.time()
    if left > 0.0:
        time.sleep(left)


def chord_error(limits, rate):
    """Return the largest distance (m) of the plan's curve from its samples' polyline."""
    amax = float(np.linalg.norm(limits.acceleration[:3]))
    return 0.125 * amax / rate ** 2


def check_limits_by_differences(rec, limits):
    """Assert every axis, linear and angular, keeps its limits on the received setpoints."""
    vmax, amax, jmax = (np.asarray(x, dtype=float)
                        for x in (limits.velocity, limits.acceleration, limits.jerk))
    t = rec['t']
    check_taylor(t, rec['position'], rec['velocity'], rec['acceleration'],
                 vmax[:3], amax[:3], jmax[:3])
    check_taylor(t, None, rec['angular_velocity'], rec['angular_acceleration'],
                 vmax[3:], amax[3:], jmax[3:])
    trajcheck.check_unit_quaternions(rec['orientation'])
    if len(t) > 4:
        u = slice(0, -1)   # the last setpoint is the exact rest, off the uniform grid
        trajcheck.check_angular_rates(t[u], rec['orientation'][u], rec['angular_velocity'][u],
                                      rec['angular_acceleration'][u], vmax[3:], amax[3:],
                                      jmax[3:])


def check_stopped_stream(rec, response, answer, before, limits, rate, first=None,
                         strict=True):
    """
    Check a stopped stream rec against the response that started it and the stop's answer.

    before: how many setpoints had arrived when the stop was asked for;
    first: the answer of an earlier stop of the same stream (the plan is
    unchanged up to its t_stop).  Sets answer.gap, the largest publication
    gap around the stop(s), s, and answer.misses, the gaps too long where
    the stop acts (check_publication_gaps), which strict asserts are none.
    """
    stamp = messages.duration_from_msg(response.trajectory.header.stamp)
    k = check_sequence(rec, rate, stamp)
    assert k[0] == 0
    t = rec['t']
    assert len(t) == answer.count, (len(t), answer.message)
    # Where and when it rests: the answer's figures, to the digits printed.
    assert abs(t[-1] - answer.rest_time) <= 0.5 * 10.0 ** -TIME_DIGITS + 1e-9, answer.message
    assert abs(stamp + t[-1] - answer.node) <= 0.5 * 10.0 ** -TIME_DIGITS + 1e-6, answer.message
    np.testing.assert_allclose(rec['position'][-1], answer.rest, rtol=0,
                               atol=0.5 * 10.0 ** -POSITION_DIGITS + 1e-12)
    # Nothing already published is changed.
    plan = messages.trajectory_to_arrays(response.trajectory)
    t_stop = answer.t_stop if first is None else first.t_stop
    kept = max(before, int(np.sum(t < t_stop - 0.5 * 10.0 ** -TIME_DIGITS)))
    assert kept <= len(plan['t'])
    for key in ('t', 'position', 'orientation', 'velocity', 'acceleration', 'angular_velocity',
                'angular_acceleration'):
        np.testing.assert_array_equal(rec[key][:kept], plan[key][:kept], err_msg=key)
    check_limits_by_differences(rec, limits)
    # Within the reported deviation of the planned path (its samples' polyline); the
    # setpoints up to kept are the plan's own (above).
    gap = trajcheck.distance_to_polyline(rec['position'][kept:], plan['position'])
    bound = answer.deviation * (1.0 + 5e-3) + chord_error(limits, rate) + 1e-9
    assert gap.max(initial=0.0) <= bound, (
        f'{gap.max():.3g} m off the planned path, the answer says at most '
        f'{answer.deviation:.3g} m: {answer.message}')
    answer.gap, answer.misses = check_publication_gaps(
        rec, [answer] if first is None else [first, answer], before, rate)
    assert not strict or not answer.misses, answer.misses
    if answer.took is not None:  # braking starts a lead after the ask (printed to 1 ms)
        assert answer.t_stop >= answer.asked + answer.lead - 1.5e-3, answer.message


def stop_at(client, recorder, request, fraction, limits, rate=RATE, strict=True):
    """
    Execute request, ask ~/stop at fraction of its motion time, check what was received.

    The instant is fraction * motion_time after the stream's start (a
    negative fraction: during the lead, before the first setpoint).

    Returns (response, parsed answer, received arrays).
    """
    recorder.clear()
    response = client.plan(request, timeout=PLAN_TIMEOUT)
    assert response.success, response.message
    stamp = messages.duration_from_msg(response.trajectory.header.stamp)
    wait_until(stamp + fraction * response.motion_time)
    before = len(recorder.snapshot()[0])
    stopped = client.stop(timeout=30.0)
    if not stopped.success and stopped.message == 'nothing is streaming':
        # Asked at the very end: the stream had ended when the request arrived.  Then it is
        # whole, as planned.
        rec = receive_all(recorder, response)
        check_stream_as_planned(rec, response, rate)
        return response, None, rec
    assert stopped.success, stopped.message
    answer = parse_stop_answer(stopped.message)
    assert recorder.wait_for_count(answer.count, answer.rest_time + 10.0), \
        f'{len(recorder.messages)} of {answer.count} setpoints arrived'
    rec = recorder.arrays()
    check_stopped_stream(rec, response, answer, before, limits, rate, strict=strict)
    return response, answer, rec


def check_stream_as_planned(rec, response, rate):
    """Assert a stream that was not stopped is the response's trajectory, whole."""
    check_sequence(rec, rate, messages.duration_from_msg(response.trajectory.header.stamp))
    plan = messages.trajectory_to_arrays(response.trajectory)
    for key in plan:
        np.testing.assert_array_equal(rec[key], plan[key], err_msg=key)


def check_pose_zones(rec, quats, positions, response, angles):
    """Assert a stop along the planned path of a pose plan keeps the pose zones."""
    trajcheck.check_pose_geometry(rec['position'], rec['orientation'], positions, quats,
                                  response.effective_blend_radii,
                                  np.minimum(angles, MAX_BLEND_ANGLE))


def limit_ratios(rec, limits):
    """Return the largest |v| / vmax, |a| / amax and |da / dt| / jmax of any axis (3,)."""
    t = rec['t']
    bounds = [np.asarray(x, dtype=float)
              for x in (limits.velocity, limits.acceleration, limits.jerk)]
    v = np.hstack([rec['velocity'], rec['angular_velocity']])
    a = np.hstack([rec['acceleration'], rec['angular_acceleration']])
    j = np.diff(a, axis=0) / np.diff(t)[:, None] if len(t) > 1 else np.zeros((0, 6))
    return np.array([float(np.max(np.abs(x) / bound, initial=0.0))
                     for x, bound in zip((v, a, j), bounds)])


def random_stop(client, recorder, limits, seed, tally):
    """Draw path and instant of seed, stop there, check; count the outcome in tally."""
    rng = np.random.default_rng(seed)
    kind, positions, quats, radii = dense_path(rng)
    angles = np.full(len(positions), 0.2) if quats is not None else ()
    request = request_of(positions, quats, radii, angles)
    response, answer, rec = stop_at(client, recorder, request, rng.uniform(-0.02, 0.5), limits,
                                    strict=False)
    tally.setdefault('kinds', set()).add(kind)
    tally['setpoints'] = tally.get('setpoints', 0) + len(rec['t'])
    methods = tally.setdefault('methods', {})
    if answer is None:
        methods['asked after the end'] = methods.get('asked after the end', 0) + 1
        return
    if answer.deviation == 0.0 and quats is not None:
        check_pose_zones(rec, quats, positions, response, angles)
    ended = answer.rest_time >= response.motion_time - 1e-9
    key = "at the plan's end" if ended else answer.method
    methods[key] = methods.get(key, 0) + 1
    tally['held'] = tally.get('held', 0) + (answer.held > 0)
    tally['worst deviation'] = max(tally.get('worst deviation', 0.0), answer.deviation)
    tally['worst gap'] = max(tally.get('worst gap', 0.0), answer.gap)
    tally.setdefault('misses', []).extend(answer.misses)
    tally.setdefault('leads', []).append(answer.lead)
    if answer.took is not None:
        tally.setdefault('costs', []).append((answer.took, seed, answer.method))
    tally['ratios'] = np.maximum(tally.get('ratios', np.zeros(3)), limit_ratios(rec, limits))


def report(text):
    """Print a figure line for the record (visible with -s)."""
    print(f'\nreliability: {text}')


def run_random_stops(client, recorder, limits, seeds):
    """Run random_stop for each seed; report and return the tally."""
    tally = {}
    start = time.monotonic()
    for seed in seeds:
        random_stop(client, recorder, limits, seed, tally)
    assert tally['kinds'] == {'helix', 'zigzag', 'poses'}
    leads = np.array(tally.get('leads', [np.nan]))
    slowest = sorted(tally.get('costs', []), reverse=True)[:SLOWEST]
    methods = ', '.join(f'{count} {name}' for name, count in sorted(tally['methods'].items()))
    report(f'{len(seeds)} random stops (seeds {seeds[0]}..{seeds[-1]}) at {RATE:g} Hz: '
           f'{methods}; worst reported deviation {tally.get("worst deviation", 0.0):.3g} m; '
           'worst |v|, |a|, |da/dt| / limit '
           + ', '.join(f'{r:.6f}' for r in tally.get('ratios', np.zeros(3)))
           + f'; lead min {np.nanmin(leads):.3f}, median {np.nanmedian(leads):.3f}, max '
           f'{np.nanmax(leads):.3f} s (per {LEAD_BLOCK} stops in turn: '
           + ', '.join(f'{np.min(block):.3f}/{np.median(block):.3f}/{np.max(block):.3f}'
                       for block in np.array_split(leads, max(1, -(-leads.size // LEAD_BLOCK))))
           + '); slowest stop computations (wall time, seed, method): '
           + ', '.join(f'{took:.3f} s ({seed}, {method})' for took, seed, method in slowest)
           + '; '
           f'{tally.get("held", 0)} held the stream, worst publication gap around a stop '
           f'{tally.get("worst gap", 0.0) * 1e3:.2f} ms ({tally.get("worst gap", 0.0) * RATE:.2f}'
           f' periods), {len(tally.get("misses", []))} too long where a stop acts; '
           f'{tally["setpoints"]} setpoints checked, {time.monotonic() - start:.1f} s')
    # The lead follows the node's own stop costs, so a stop outlasting it is the exception
    # (a cost far above the last ones'): were it the rule, the lead would not work.
    assert tally.get('held', 0) <= len(seeds) // 2, f'{tally["held"]} of {len(seeds)} held'
    misses = tally.get('misses', [])
    allowed, per = SCHEDULING_MISSES
    assert len(misses) <= allowed + len(seeds) // per, misses
    return tally


def test_random_stops(client, recorder, config):
    """The first CI_STOPS seeded stops over dense paths pass every check on the stream."""
    # How many brake by which method or reach the end depends on the lead (the node's stop
    # computation time): reported, not asserted.
    run_random_stops(client, recorder, config, list(range(CI_STOPS)))


@pytest.mark.soak
def test_soak_random_stops(client, recorder, config):
    """The other STOPS - CI_STOPS seeded stops (-m soak)."""
    run_random_stops(client, recorder, config, list(range(CI_STOPS, STOPS)))


def test_stop_during_the_lead_and_the_first_period(client, recorder, config):
    """A stop asked before the first setpoint, or just after it, brakes a lead later."""
    positions = dense_path(np.random.default_rng(1000))[1]
    for fraction in (-1.0, 0.0):
        for attempt in range(1, LATE_ASKS + 1):
            _, answer, rec = stop_at(client, recorder, request_of(positions, None, ()),
                                     fraction, config)
            if answer is not None:
                break
            # The motion lasts well under a second: under load the stop request arrived
            # after its end (stop_at checked the stream whole, as planned).  Asked again.
            report(f'stop asked at {fraction:g} x the motion time arrived after the motion '
                   f'(attempt {attempt} of {LATE_ASKS})')
        assert answer is not None and answer.rest_time < rec['t'][-1] + 1e-3
        report(f'stop asked at {fraction:g} x the motion time: braking from t = '
               f'{answer.t_stop:.3f} s, at rest at t = {answer.rest_time:.3f} s, '
               f'{len(rec["t"])} setpoints')


def quiet_rate(motion_time, low=10, high=40):
    """Return an update rate (Hz) whose last period (before motion_time) is at least half one."""
    for rate in range(low, high):
        if (motion_time * rate) % 1.0 >= 0.5:
            return float(rate)
    return float(low)


def test_stop_during_the_last_period(client, recorder, config):
    """A stop asked once the last full-period setpoint is out leaves the stream as planned."""
    positions = dense_path(np.random.default_rng(1001))[1]
    plan_only = client.plan(request_of(positions, None, (), execute=False), timeout=PLAN_TIMEOUT)
    rate = quiet_rate(plan_only.motion_time)
    assert client.set_parameters({'update_rate': rate})['update_rate'].successful
    try:
        recorder.clear()
        response = client.plan(request_of(positions, None, ()), timeout=PLAN_TIMEOUT)
        assert response.success, response.message
        count = len(response.trajectory.points)
        assert recorder.wait_for_count(count - 1, response.motion_time + 10.0)
        stopped = client.stop()
        rec = receive_all(recorder, response)
    finally:
        client.set_parameters({'update_rate': RATE})
    # It rests at the place, at the planned end: either the stop came in time and says so,
    # or the stream had ended when it arrived.
    check_stream_as_planned(rec, response, rate)
    if stopped.success:
        answer = parse_stop_answer(stopped.message)
        check_stopped_stream(rec, response, answer, count - 1, config, rate)
        np.testing.assert_allclose(answer.rest, positions[-1], atol=1e-4)
    else:
        assert stopped.message == 'nothing is streaming', stopped.message
    report(f'stop in the last period ({rate:g} Hz): {stopped.message}')


def test_stop_twice(client, recorder, config):
    """A second stop while the first one brakes keeps the first's stream (or one from later)."""
    positions = dense_path(np.random.default_rng(1002))[1]
    response = client.plan(request_of(positions, None, ()), timeout=PLAN_TIMEOUT)
    assert response.success, response.message
    stamp = messages.duration_from_msg(response.trajectory.header.stamp)
    wait_until(stamp + 0.3 * response.motion_time)
    before = len(recorder.snapshot()[0])
    first, second = client.stop(timeout=30.0), client.stop(timeout=30.0)
    assert first.success, first.message
    # The second stop's instant is a lead ahead: a braking over by then leaves it the first's
    # rest (answered as a stop at the end), one over before it is asked finds nothing.
    assert second.success or second.message == 'nothing is streaming', second.message
    answers = [parse_stop_answer(a.message) for a in (first, second) if a.success]
    last = answers[-1]
    assert recorder.wait_for_count(last.count, last.rest_time + 10.0)
    rec = recorder.arrays()
    check_stopped_stream(rec, response, last, before, config, RATE,
                         first=answers[0] if second.success else None)
    assert last.t_stop >= answers[0].t_stop
    report(f'stop twice: first from t = {answers[0].t_stop:.3f} s to rest at '
           f'{answers[0].rest_time:.3f} s, second '
           + (f'from {last.t_stop:.3f} s to rest at {last.rest_time:.3f} s' if second.success
              else 'after the rest: nothing is streaming'))


def test_stop_while_a_plan_only_call_runs(client, recorder, config):
    """A stop while a large plan-only request is planned: both answered, both right."""
    rng = np.random.default_rng(1003)
    positions = dense_path(rng)[1]
    # A helix of 300 waypoints 5 mm apart (radius 0.3 m): seconds of planning, sampling and
    # answering at RATE.
    angle = np.arange(300) * 0.005 / 0.3
    big = np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(300)])
    out = {}

    def plan_big():
        out['response'] = client.plan(make_request(big), timeout=300.0)
        out['answered'] = time.monotonic()

    response = client.plan(request_of(positions, None, ()), timeout=PLAN_TIMEOUT)
    assert response.success, response.message
    worker = threading.Thread(target=plan_big)
    worker.start()
    try:
        stamp = messages.duration_from_msg(response.trajectory.header.stamp)
        wait_until(stamp + 0.2 * response.motion_time)
        before = len(recorder.snapshot()[0])
        asked = time.monotonic()
        stopped = client.stop(timeout=30.0)
        assert stopped.success, stopped.message
        answer = parse_stop_answer(stopped.message)
        assert recorder.wait_for_count(answer.count, answer.rest_time + 10.0)
        check_stopped_stream(recorder.arrays(), response, answer, before, config, RATE)
    finally:
        worker.join(300.0)
    assert out['answered'] > asked, 'the plan-only call was still running when stop was asked'
    planned = out['response']
    assert planned.success, planned.message
    arr = messages.trajectory_to_arrays(planned.trajectory)
    np.testing.assert_allclose(arr['position'][[0, -1]], big[[0, -1]], atol=1e-12)
    assert int(messages.duration_from_msg(planned.trajectory.header.stamp)) == 0
    report(f'stop while a {len(big)}-waypoint plan-only call ran: stop answered, the plan '
           f'{out["answered"] - asked:.2f} s after the stop was asked (planning '
           f'{planned.planning_time:.2f} s); the stop: {stopped.message}')
