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
The latched views of the latest plan: ~/trajectory, ~/planned_path and ~/markers.

marker_array() builds the RViz markers of a plan (pure); Views publishes
the three topics off the caller's path: publish() queues the latest plan
and a guard condition's callback builds and sends the messages, to topics
that have a subscriber.
"""

import threading

from geometry_msgs.msg import Point
from geometry_msgs.msg import Pose
from nav_msgs.msg import Path
import numpy as np
from pickplace_ros import messages
from pickplace_ros.qos import LATCHED_QOS
from rclpy.event_handler import PublisherEventCallbacks
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

#: Marker namespaces of marker_array(), in the order they appear.
MARKER_NAMESPACES = ('waypoints', 'blend_zones', 'path')
_WAYPOINT_COLOR = (0.9, 0.3, 0.1, 1.0)
_BLEND_COLOR = (0.2, 0.5, 1.0, 0.25)
_PATH_COLOR = (0.1, 0.8, 0.2, 1.0)


def _marker(header, namespace, marker_id, marker_type, scale, rgba):
    """Return an ADD Marker at the identity pose, scale (m) on all three axes, colour rgba."""
    marker = Marker(header=header, ns=namespace, id=marker_id, type=marker_type,
                    action=Marker.ADD, pose=Pose())
    marker.scale.x = marker.scale.y = marker.scale.z = float(scale)
    r, g, b, a = rgba
    marker.color = ColorRGBA(r=r, g=g, b=b, a=a)
    return marker


def marker_array(waypoints, blend_radii, path_positions, frame_id, stamp=None,
                 waypoint_diameter=0.02, line_width=0.005):
    """
    Build a self-contained MarkerArray of one plan for RViz.

    waypoints: (N, 3) in m; blend_radii: (N,) effective blend radius per
    waypoint in m (zones drawn where > 0); path_positions: (K, 3) sampled
    positions in m; waypoint_diameter, line_width in m.  The array starts
    with a DELETEALL marker (so it replaces any earlier plan), then namespace
    'waypoints' (one SPHERE_LIST), 'blend_zones' (one transparent SPHERE of
    diameter 2 * radius per blended waypoint, id = waypoint index) and
    'path' (one LINE_STRIP).
    """
    header = Header(frame_id=frame_id)
    if stamp is not None:
        header.stamp = stamp
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    radii = np.asarray(blend_radii, dtype=float).reshape(-1)
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    spheres = _marker(header, MARKER_NAMESPACES[0], 0, Marker.SPHERE_LIST,
                      waypoint_diameter, _WAYPOINT_COLOR)
    spheres.points = messages.point_messages(waypoints)
    markers.append(spheres)
    for i, ((x, y, z), r) in enumerate(zip(waypoints.tolist(), radii.tolist())):
        if r > 0.0:
            zone = _marker(header, MARKER_NAMESPACES[1], i, Marker.SPHERE, 2.0 * r,
                           _BLEND_COLOR)
            zone.pose.position = Point(x=x, y=y, z=z)
            markers.append(zone)
    line = _marker(header, MARKER_NAMESPACES[2], 0, Marker.LINE_STRIP, line_width, _PATH_COLOR)
    line.points = messages.point_messages(path_positions)
    markers.append(line)
    return MarkerArray(markers=markers)


class Views:
    """
    The three latched topics of a node; publish() returns at once, the latest plan wins.

    A topic's message is built and published only once it has a subscriber:
    until then the latest plan's stays pending, and the subscriber's arrival
    (the publisher's matched event) sends it.  Either the middleware holds
    the latest plan (transient local) or this does; plan-only calls that
    nobody watches cost no views (about as much CPU as the response).
    """

    def __init__(self, node, callback_group, on_error):
        """Create the publishers on node; on_error(where) logs an exception being handled."""
        self._on_error = on_error
        self._lock = threading.Lock()
        self._pending = {}
        self._publishers = {
            topic: node.create_publisher(
                msg_type, f'~/{topic}', LATCHED_QOS, callback_group=callback_group,
                event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
            for topic, msg_type in (('trajectory', MultiDOFJointTrajectory),
                                    ('planned_path', Path), ('markers', MarkerArray))}
        self._trigger = node.create_guard_condition(self._on_trigger,
                                                    callback_group=callback_group)

    def publish(self, plan, trajectory_msg, sample, stamp):
        """
        Queue the views of a plan; they go out soon after, to the topics with subscribers.

        plan: the requests.Plan (its poses, frame and effective blend radii);
        trajectory_msg: the whole MultiDOFJointTrajectory; sample: the
        PoseSample arrays streamed (K, ...); stamp: the start time, or None
        for a plan-only call.  A newer plan replaces this one where it is
        still pending.
        """
        frame_id = plan.job.frame_id
        builders = {
            'trajectory': lambda: trajectory_msg,
            'planned_path': lambda: messages.arrays_to_path(
                sample.position, sample.orientation, frame_id, stamp),
            'markers': lambda: marker_array(
                plan.job.positions, plan.trajectory.effective_blend_radii, sample.position,
                frame_id),
        }
        with self._lock:
            self._pending.update(builders)
        self._trigger.trigger()

    def _on_matched(self, info):
        if info.current_count_change > 0:
            self._trigger.trigger()

    def _on_trigger(self):
        try:
            with self._lock:
                ready = [(topic, self._pending.pop(topic)) for topic in list(self._pending)
                         if self._publishers[topic].get_subscription_count() > 0]
            for topic, build in ready:
                self._publishers[topic].publish(build())
        except Exception:  # noqa: B902 (nothing may escape a callback)
            self._on_error('latched topics')
