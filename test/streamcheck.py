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
Checks of trajectories as the node's messages carry them (shared by the test_node_* modules).

They take the arrays of messages.points_to_arrays / setpoints_to_arrays
(times in s, positions in m, ...) and the node's limits, never the
planner's bookkeeping.
"""

import re
from types import SimpleNamespace

import numpy as np


def check_increasing(t, where):
    """Assert times (K,) s strictly increase: no duplicate, no step back."""
    steps = np.diff(np.asarray(t, dtype=float))
    bad = np.flatnonzero(steps <= 0.0)
    assert not bad.size, (f'{where}: time_from_start not strictly increasing at samples '
                          f'{bad[:5].tolist()}: {np.asarray(t)[bad[0]:bad[0] + 2].tolist()}')


def receive_all(recorder, response, timeout=None):
    """
    Wait for the whole stream of an executed PlanPath response; return its recorded arrays.

    Asserts that exactly as many setpoints as the response's points arrived.
    """
    count = len(response.trajectory.points)
    assert recorder.wait_for_count(count, timeout or response.motion_time + 10.0), \
        f'{len(recorder.messages)} of {count} setpoints arrived'
    recorder.wait_until_quiet(0.2, timeout=5.0)
    recorded = recorder.arrays()
    assert len(recorded['t']) == count
    return recorded


def check_sequence(recorded, rate, stamp):
    """
    Check a recorded stream: k = 0.. (or a contiguous run) at k / rate, one stamp, rest at the end.

    recorded: setpoints_to_arrays of the stream; stamp: its header.stamp, s.
    Returns the sample numbers k of all but the last setpoint.
    """
    t = recorded['t']
    k = np.round(t[:-1] * rate).astype(int)
    assert np.all(np.diff(k) == 1), 'every k once, in order'
    np.testing.assert_allclose(t[:-1], k / rate, rtol=0, atol=1e-9)
    assert 0.0 < t[-1] - t[-2] <= 1.0 / rate + 1e-9
    np.testing.assert_array_equal(recorded['stamp'], np.full(len(t), stamp))
    assert not np.any(recorded['velocity'][-1]) and not np.any(recorded['acceleration'][-1])
    return k


def check_taylor(t, p, v, a, vmax, amax, jmax):
    """
    Assert samples (K,) s, (K, 3) m, m/s, m/s^2 keep the limits (3,), by finite differences.

    Bounds from Taylor's theorem with |jerk| <= jmax over a step dt:
    |dp/dt - v - a dt/2| <= jmax dt^2 / 6 and |dv/dt - a| <= jmax dt / 2;
    time_from_start has 1 ns resolution, allowed for as relative error in dt.
    p None: the rates only (angular velocity and acceleration have no position).
    """
    assert np.all(np.abs(v) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(a) <= amax * (1 + 1e-9))
    dt = np.diff(t)[:, None]
    slack = 2e-9 / dt
    assert p is None or np.all(np.abs(np.diff(p, axis=0) / dt - v[:-1] - a[:-1] * dt / 2)
                               <= jmax * dt ** 2 / 6 + vmax * slack + 1e-12)
    assert np.all(np.abs(np.diff(v, axis=0) / dt - a[:-1]) <= jmax * dt / 2 + amax * slack)
    assert np.all(np.abs(np.diff(a, axis=0)) / dt <= jmax * (1 + slack + 1e-9))


#: A stop's answer (motion.stopping_message, lead_message) prints t and positions to these
#: many decimals (s, m).
TIME_DIGITS, POSITION_DIGITS = 3, 4

_ANSWER = re.compile(
    r'stopping from t = (?P<t_stop>[-0-9.]+) s of the trajectory (?P<how>.*?): at rest at '
    r'\((?P<rest>[^)]*)\) m, t = (?P<node>[-0-9.]+) s on the node clock \([-0-9.]+ s from '
    r'now, (?P<rest_time>[-0-9.]+) s of the trajectory\), (?P<count>\d+) setpoints in all')
_DEVIATION = re.compile(r'at most (?P<d>[-0-9.e+]+) m off the planned path')
_LEAD = re.compile(r'; asked at t = (?P<asked>[-0-9.]+) s, led by (?P<lead>[0-9.]+) s'
                   r'( \(computed in (?P<took>[0-9.]+) s\))?')
_HELD = re.compile(r': (?P<held>\d+) setpoint\(s\) held, the first (?P<late>[0-9.]+) ms late')
#: Where a stop acts on the stream (the setpoints around its instant, where a stall would
#: be, and those due when its tail reached the publisher) no two setpoints are published
#: more than MAX_GAP periods apart, unless the answer says the stop held the stream (then by
#: the hold it reports, into its first braking setpoint).  AROUND: setpoints each side.
#: The largest gap from the last setpoint received before the stop was asked to AFTER past
#: its instant is reported.  A setpoint publisher descheduled by the machine (1 wake-up in
#: ~3,000 over 1.5 periods late at 500 Hz, load average 8 on 2 cores) makes a gap anywhere.
MAX_GAP = 1.5
AROUND = 2
AFTER = 10


def parse_stop_answer(message):
    """
    Return the fields of a ~/stop answer (or of a cancelled goal's result message).

    t_stop, rest (3,), node, rest_time, count, deviation, method (the
    brake's: time-scaling, path-brake, per-axis brake); asked and lead
    (s), took (s, its computation, None if the stream ended first), held
    (setpoints held for the stop) and late (s, the first of them).
    """
    found = _ANSWER.search(message)
    assert found, f'not a stop answer: {message!r}'
    how = found['how']
    method = re.fullmatch(r'along the planned path \((?P<m>[-a-z]+)\)', how)
    if method:
        deviation, method = 0.0, method['m']
    else:
        method = 'per-axis brake'
        off = _DEVIATION.search(how)
        assert off, f'the answer says neither on the path nor how far off: {message!r}'
        deviation = float(off['d'])
    lead = _LEAD.search(message)
    assert lead, f'the answer does not say when it was asked and its lead: {message!r}'
    held = _HELD.search(message)
    return SimpleNamespace(t_stop=float(found['t_stop']), node=float(found['node']),
                           rest=np.array([float(x) for x in found['rest'].split(',')]),
                           rest_time=float(found['rest_time']), count=int(found['count']),
                           deviation=deviation, method=method, asked=float(lead['asked']),
                           lead=float(lead['lead']),
                           took=float(lead['took']) if lead['took'] else None,
                           held=int(held['held']) if held else 0,
                           late=float(held['late']) * 1e-3 if held else 0.0, message=message)


def check_publication_gaps(rec, answers, before, rate):
    """
    Return (the largest gap around the stops but for reported holds, s; those too long).

    Checked on the publication stamps the middleware gives each received
    setpoint (the node's system clock), see MAX_GAP: answers, the parsed
    answers of the stops of this stream, in order; before, how many
    setpoints had arrived when the first was asked.  Each gap too long
    where a stop acts is described by a line of text.
    """
    sent, t = rec['sent'], rec['t']
    assert sent.size == t.size and np.all(sent > 0), 'every setpoint has a publication stamp'
    gaps = np.diff(sent)
    if not gaps.size:
        return 0.0, []
    allowed = np.full(len(gaps), MAX_GAP / rate)
    checked = np.zeros(len(gaps), dtype=bool)
    last = 0
    for answer in answers:
        instant = int(np.argmin(np.abs(t - answer.t_stop)))
        last = max(last, instant)
        checked[max(instant - AROUND, 0):instant + AROUND + 1] = True
        if answer.held and instant < len(gaps):
            allowed[instant] += answer.late + 1e-4  # printed to 0.1 ms
        if answer.took is not None:  # the tail reached the publisher about then
            due = int(np.searchsorted(t, answer.asked + answer.took))
            checked[max(due - AROUND, 0):due + AROUND + 1] = True
    misses = [f'setpoints {k} and {k + 1} (t = {t[k]:.4f} s) published {gaps[k] * 1e3:.2f} ms '
              f'apart, {gaps[k] * rate:.2f} periods (stop from t = {answers[-1].t_stop:.3f} s): '
              f'{answers[-1].message}' for k in np.flatnonzero(checked & (gaps > allowed))]
    # The largest gap but for the holds the answers report.
    window = (gaps - (allowed - MAX_GAP / rate))[max(before - 1, 0):last + AFTER + 1]
    return float(window.max(initial=0.0)), misses
