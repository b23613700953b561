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
How far ahead of the stream a stop starts: the lead, from the node's own stop computations.

A stop is computed from an instant the stream has not reached yet (see
motion.Stopper) and spliced there: far enough ahead that the computation
is done before the stream gets there (else the publisher holds the stream
from that instant until it is: a gap, then a burst), and no further (every
second of lead is a second more of the plan before braking starts).
StopLead keeps the wall time of the node's last WINDOW stops, from the
freeze to the tail handed over, and leads by the costliest of them but
OUTLIERS (of 100: their 99th percentile by rank) times FACTOR plus MARGIN,
at most LEAD_MAX s; urgent() runs the computation ahead of the machine's
other work, which keeps the lead short.
"""

from collections import deque
import contextlib
import os
import threading

#: Stops remembered: the lead follows the machine's load over the last ones.
WINDOW = 100
#: The costliest stops of the window not led for: one stop far above the others (0.77 s
#: among 0.05-0.2 s) set an interpolated 99th percentile to ~0.98 s, and every one of the
#: next WINDOW stops then braked up to a second later than needed.  A stop that runs over
#: its lead holds the stream and says so; it takes OUTLIERS + 1 such stops to set the lead.
OUTLIERS = 1
#: The factor and margin (s) of the cost led by: room for a stop costlier than the ones
#: seen, and for the freeze's and the tail's round trips.
FACTOR = 1.25
MARGIN = 0.02
#: The longest lead, s: a stop slower than that holds the stream rather than run on.
LEAD_MAX = 1.0
#: Until MEASURED_FIRST stops are measured, a stop is taken to cost at least PRIOR_COST s:
#: the slowest stop computation measured on the project's 2-core machine (0.141 s of CPU,
#: a dense 6-D pose helix; bench/stopping.py), so that a node's first stops are led too.
PRIOR_COST = 0.15
MEASURED_FIRST = 5
#: The real-time priority (SCHED_RR) of a thread computing a stop (urgent): ahead of every
#: process of the default policy, behind the setpoint publisher's REALTIME_PRIORITY (10).
URGENT_PRIORITY = 1


class StopLead:
    """
    The lead of the next stop (seconds()), from the measured cost of the last ones (record()).

    Not locked: the stops that use it run one at a time (Stopper.computing).
    """

    def __init__(self, window=WINDOW):
        self._costs = deque(maxlen=window)

    def record(self, seconds):
        """Remember that a stop took seconds (wall time, freeze to tail)."""
        self._costs.append(float(seconds))

    def cost(self):
        """Return the stop cost led for, s: the costliest measured but OUTLIERS (or the prior)."""
        ranked = sorted(self._costs)
        measured = ranked[max(len(ranked) - 1 - OUTLIERS, 0)] if ranked else 0.0
        return measured if len(ranked) >= MEASURED_FIRST else max(measured, PRIOR_COST)

    def seconds(self):
        """Return the lead of the next stop, s: FACTOR * cost + MARGIN, at most LEAD_MAX."""
        return min(LEAD_MAX, FACTOR * self.cost() + MARGIN)


@contextlib.contextmanager
def urgent(priority=URGENT_PRIORITY):
    """
    Run the block with this thread under SCHED_RR at priority (Linux: per thread), then as before.

    The stop's computation is what the lead waits for.  On a loaded
    machine a thread of the default policy gets its share of the CPU only:
    a stop of 70 ms of CPU took 140-220 ms at a load average of 7 on 2
    cores, and a lower niceness does not help where the kernel groups
    processes by session (autogroup); under SCHED_RR it took 66-69 ms.
    Priority 1 is below the setpoint publisher's (setpoint_process), so
    the stream is never held up by it, and the kernel's real-time
    throttling leaves other work 5 % of a core meanwhile.  Where a
    real-time policy is not allowed (neither root nor CAP_SYS_NICE nor an
    rtprio limit) the block runs as it is.
    """
    thread = threading.get_native_id()
    try:
        before = os.sched_getscheduler(thread), os.sched_getparam(thread)
        os.sched_setscheduler(thread, os.SCHED_RR, os.sched_param(priority))
    except (AttributeError, OSError):
        before = None
    try:
        yield
    finally:
        if before is not None:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(thread, *before)
