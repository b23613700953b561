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
A setpoint stream: the samples of one plan, when each is due, and its stop.

Pure bookkeeping on the node clock (integers in ns), no ROS entities: the
setpoint publisher (pickplace_ros.setpoint_process) publishes sample k at
its due time t0 + times[k]; the node's Motion replaces the tail to stop.
"""

import math
import time

import numpy as np
from pickplace_ros import messages

#: The stream starts this long after the plan, plus STREAM_LEAD_PER_SAMPLE per sample: the
#: response and the latched topics are converted to C (holding the GIL) before the first
#: setpoint is due, instead of delaying the first setpoints into a burst.
STREAM_LEAD = 0.02
STREAM_LEAD_PER_SAMPLE = 30e-6
#: Phases of a setpoint, as the action feedback names them.
SEGMENT, BLEND, STOPPING = 'segment', 'blend', 'stopping'
#: Two poses are the same when within this distance (m) and angle (rad).
POSE_TOLERANCE_M = 1e-6
POSE_TOLERANCE_RAD = 1e-6


def seconds_to_ns(seconds):
    """Return a time in s as whole ns."""
    return int(round(seconds * 1e9))


def lead_start_ns(now_ns, rate, count):
    """
    Return the start time (ns) of a stream of count samples at rate Hz planned at now_ns.

    The lead is a whole number of periods, so that the sample times stay
    on the grid of now_ns + k / rate.
    """
    periods = math.ceil((STREAM_LEAD + STREAM_LEAD_PER_SAMPLE * count) * rate)
    return now_ns + seconds_to_ns(periods / rate)


def next_start_ns(end_ns, rate):
    """Return the start (ns) of a stream that follows one ending at end_ns: one period later."""
    return end_ns + seconds_to_ns(1.0 / rate)


def due_times_ns(t0_ns, times):
    """Return the due times (K,) int64 ns (node clock) of samples at times (K,) s after t0_ns."""
    return t0_ns + np.round(np.asarray(times, dtype=float) * 1e9).astype(np.int64)


def phase_starts(phase, waypoint):
    """Return (K,) bool: True where a sample starts the stream or a phase (or another pose's)."""
    starts = np.ones(len(phase), dtype=bool)
    starts[1:] = (phase[1:] != phase[:-1]) | (waypoint[1:] != waypoint[:-1])
    return starts


def phases(trajectory, times):
    """
    Return (phase (K,) str, waypoint (K,) int) of the samples at times (K,) s.

    trajectory.intervals gives (kind, planned index, t_start, t_end);
    trajectory.input_index maps a planned pose to its request pose.  A
    segment reports its start pose, a blend its pose.
    """
    intervals = trajectory.intervals
    if not intervals:
        return np.full(len(times), SEGMENT, dtype=object), np.zeros(len(times), dtype=int)
    starts = np.array([iv[2] for iv in intervals])
    at = np.clip(np.searchsorted(starts, times, side='right') - 1, 0, len(intervals) - 1)
    kinds = np.array([iv[0] for iv in intervals], dtype=object)
    planned = np.array([iv[1] for iv in intervals], dtype=int)
    inputs = np.asarray(trajectory.input_index, dtype=int)
    return kinds[at], inputs[planned[at]]


def stop_phases(trajectory, times, stopped_at):
    """
    Return (phase, waypoint) of a stop's samples at times (K,) s: the plan's, then STOPPING.

    Up to the (first) stop, at stopped_at s, the phases are the planned
    trajectory's; after it the samples are braking, at the pose before.
    """
    phase, waypoint = phases(trajectory, times)
    stopping = times > stopped_at
    phase[stopping] = STOPPING
    before = np.flatnonzero(~stopping)
    waypoint[stopping] = waypoint[before[-1]] if before.size else 0
    return phase, waypoint


def pose_gap(position_a, quaternion_a, position_b, quaternion_b):
    """Return (distance m, angle rad) between two poses; quaternions x, y, z, w (either sign)."""
    distance = float(np.linalg.norm(np.asarray(position_a) - np.asarray(position_b)))
    qa = np.asarray(quaternion_a, dtype=float)
    qb = np.asarray(quaternion_b, dtype=float)
    dot = abs(float(qa @ qb)) / (np.linalg.norm(qa) * np.linalg.norm(qb))
    return distance, 2.0 * math.acos(min(1.0, dot))


def same_pose(position_a, quaternion_a, position_b, quaternion_b):
    """Return True if two poses agree within POSE_TOLERANCE_M and POSE_TOLERANCE_RAD."""
    distance, angle = pose_gap(position_a, quaternion_a, position_b, quaternion_b)
    return distance <= POSE_TOLERANCE_M and angle <= POSE_TOLERANCE_RAD


def splice(old, new, at):
    """Return the PoseSample old up to index at (exclusive), then new from at on (same fields)."""
    return type(new)(*(np.concatenate([a[:at], b[at:]]) for a, b in zip(old, new)))


def brake(trajectory, t_stop, rate):
    """
    Compute the stop of trajectory from t_stop (s); return (stopped, times, sample).

    stopped: trajectory.stop_trajectory(t_stop), equal to trajectory up to
    t_stop, then at rest within the limits: along the same path where a
    time-scaling of it stops soon enough, else by the per-axis brake
    (stopped.method, stopped.path_deviation say which and how far from the
    path); times, sample: it sampled at rate Hz.
    """
    stopped = trajectory.stop_trajectory(t_stop)
    times, sample = stopped.sample_uniform(rate)
    return stopped, times, sample


def warm_up_stop():
    """
    Compute the stop of a small pose plan once; return how long it took (s).

    The first stop computed in a process takes about ten times the next
    (1.1 s against 0.12 s here: numpy's first use of its routines), and a
    stop is computed while the stream runs on: its start is that much
    later.  The node does this once at start.
    """
    from pickplace_ros.planner import Limits, plan_poses

    start = time.perf_counter()
    limits = Limits([1.0] * 6, [5.0] * 6, [50.0] * 6)
    turn = math.sin(math.pi / 8), math.cos(math.pi / 8)
    trajectory = plan_poses(
        np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.3, 0.1]]),
        np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, *turn], [0.0, 0.0, 0.0, 1.0]]),
        [0.0, 0.05, 0.0], [0.0, 0.2, 0.0], limits, mode='fast')
    brake(trajectory, 0.5 * trajectory.duration, 100.0)
    return time.perf_counter() - start


class Stream:
    """
    The samples of one executing plan and its progress: their one owner.

    Held once: times (K,) s, sample (PoseSample arrays, (K, ...)), points
    (their K messages); a stop's tail is spliced in here (splice), the
    publisher gets only what it has still to publish.  t0_ns: start on the
    node clock; next_index: the first sample not yet published; owner: a
    goal, or None (PlanPath); stopped_at: the time (s) a stop braked from.

    Who publishes sets the hooks: progress() returns next_index as it
    counts it (until settle()); freeze_sink(stream, lead_ns) begins a stop
    lead_ns ahead and returns its instant's index (the plan goes out up to
    it, nothing later until the tail comes) or None; tail_sink(stream,
    first, times, sample, starts) hands the stop's samples from index
    first on over, returns (first, held, late, took) (None: refused; see
    publisher_link.replace_tail); release_sink(stream) gives a frozen stop
    up.  Without them the stop starts at the next sample (no lead).
    """

    def __init__(self, plan, t0_ns, owner=None):
        self.plan = plan
        self.owner = owner
        self.trajectory = plan.trajectory
        self.times = plan.times
        self.sample = plan.sample
        self.points = plan.points
        self.rate = plan.rate
        self.t0_ns = t0_ns
        self.stamp = messages.time_from_ns(t0_ns)
        self.header = messages.setpoint_header(plan.job.frame_id, self.stamp)
        self.joint_names = [plan.config.joint_name]
        self.phase, self.waypoint = phases(plan.trajectory, plan.times)
        self.stopped_at = None
        self.progress = None
        self.freeze_sink = self.tail_sink = self.release_sink = None
        #: Index of the stop instant while a stop is frozen in the publisher, or None.
        self.frozen = None
        #: The last stop's (setpoints held for its tail, how late the first was s, freeze to
        #: tail s or None: no publisher).
        self.hold = (0, 0.0, None)
        self._published = 0

    @property
    def next_index(self):
        """Return the first sample not yet published (the publisher's count while it runs)."""
        return self._published if self.progress is None else self.progress()

    @next_index.setter
    def next_index(self, value):
        self._published = value

    def settle(self, published):
        """Fix next_index at published: the publisher is done with this stream."""
        self.progress = None
        self._published = published

    @property
    def done(self):
        """Return True once every sample is published (and the publisher said so)."""
        return self.progress is None and self._published >= len(self.times)

    @property
    def end_ns(self):
        """Time of the last sample on the node clock, ns."""
        return self.t0_ns + seconds_to_ns(self.times[-1])

    @property
    def stopped_early(self):
        """Return True if a stop brought the stream to rest before the planned end."""
        return bool(self.stopped_at is not None and self.times[-1] < self.motion_time - 1e-9)

    @property
    def motion_time(self):
        """Return the planned duration, s (before any stop)."""
        return float(self.plan.trajectory.duration)

    def due_ns(self):
        """Return the due times (K,) int64 ns of the samples on the node clock: t0 + times."""
        return due_times_ns(self.t0_ns, self.times)

    def due(self, now_ns):
        """Return how many samples are due at now_ns (ns on the node clock)."""
        return int(np.searchsorted(self.due_ns(), now_ns, side='right'))

    def phase_changed(self, index):
        """Return True if sample index starts the stream or a phase (or another pose's)."""
        if index == 0:
            return True
        return (self.phase[index] != self.phase[index - 1]
                or self.waypoint[index] != self.waypoint[index - 1])

    def phase_starts(self):
        """Return (K,) bool, True where phase_changed: where a goal's feedback is due."""
        return phase_starts(self.phase, self.waypoint)

    def last_pose(self):
        """Return (position (3,) m, quaternion (4,)) of the last sample: where it comes to rest."""
        return self.sample.position[-1], self.sample.orientation[-1]

    def freeze(self, lead_ns=0):
        """
        Begin a stop lead_ns ahead; return its instant, the trajectory time (s) to brake from.

        The instant is the first sample not yet published due lead_ns or
        more from now (the publisher's choice, when there is one: it
        publishes the plan up to it and holds every later sample until the
        tail comes, so the stop never starts later than that).  None: the
        instant is the last sample or past it, the stream ends there anyway.
        """
        if self.freeze_sink is not None:
            self.frozen = self.freeze_sink(self, lead_ns)
        else:
            upcoming = self.next_index
            self.frozen = upcoming if upcoming < len(self.times) - 1 else None
        return None if self.frozen is None else float(self.times[self.frozen])

    def release(self):
        """Give up a frozen stop (it failed): the publisher goes on with the plan."""
        if self.frozen is not None and self.release_sink is not None:
            self.release_sink(self)
        self.frozen = None

    def replace_tail(self, stopped, times, sample, t_stop):
        """
        Replace the samples past the frozen stop instant t_stop by a stop's; return '' or why not.

        stopped: the stop trajectory (equal to the running one up to t_stop
        s, then braking to rest); times (K',) and sample: it sampled at the
        stream's rate from 0.  'late': without a publisher to hold them,
        samples past t_stop are out already.  Sets hold (see __init__).
        """
        frozen = self.frozen
        first = self.next_index if frozen is None else frozen + 1
        if frozen is None and first and self.times[first - 1] > t_stop:
            return 'late'
        kept = min(int(np.searchsorted(self.times, t_stop, side='right')), len(self.times) - 1)
        if len(times) < kept or not np.allclose(
                times[:kept], self.times[:kept], rtol=0.0, atol=1e-9):
            self.release()
            return 'the stop trajectory is not on the running time base'
        stopped_at = t_stop if self.stopped_at is None else min(t_stop, self.stopped_at)
        phase, waypoint = stop_phases(self.plan.trajectory, times, stopped_at)
        taken = (first, 0, 0.0, None) if self.tail_sink is None else self.tail_sink(
            self, first, times[first:], type(sample)(*(a[first:] for a in sample)),
            phase_starts(phase, waypoint)[first:])
        if taken is None:
            self.release()
            return 'the setpoint publisher did not take the stop'
        self.hold = tuple(taken[1:])
        self.frozen = None
        self.points = self.points[:first] + messages.pose_trajectory_points(
            times, sample, start=first)
        self.sample = splice(self.sample, sample, first)
        self.times = times
        self.trajectory = stopped
        self.stopped_at = stopped_at
        self.phase, self.waypoint = phase, waypoint
        return ''
