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

"""The QoS profiles of the node's topics, shared by the node and its clients."""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

#: Depth of the setpoint writer's history (KEEP_LAST, reliable): the setpoints a reader may
#: fall behind and still get every one, by retransmission.  With 10 (40 ms at 250 Hz) a
#: reader held up while a 10,000-waypoint response arrived lost 3 setpoints.  How many stale
#: setpoints a controller works off is its own subscription's depth, not this.
SETPOINT_DEPTH = 1000

#: ~/setpoints: reliable, volatile (a late joiner gets only what is still to come).
SETPOINT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SETPOINT_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)

#: ~/trajectory, ~/planned_path, ~/markers: the latest plan, kept for late joiners.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Subscriber side of the setpoint stream: deep, so that a burst is never dropped there.
RECORDER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
