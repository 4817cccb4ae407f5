"""
The TF frames of the gripper as plain data, and their ``geometry_msgs/TransformStamped`` form.

Wrenches and contact events are stamped in the sensor frames (``left_fingertip``,
``right_fingertip``), poses and markers in ``world``. gripper_sim publishes the transforms that
join them (where ``tf2_msgs`` is installed, see
:class:`~rcerrt_ros.nodes.gripper_sim_node.GripperSimNode`):

* ``world -> gripper`` on ``/tf``: the true gripper pose, at the ground-truth rate;
* ``gripper -> <sensor>`` on ``/tf_static``: a translation to the pad's centroid, no rotation,
  because a sensor frame has the gripper frame's axes and its origin at the pad centroid (as the
  simulator measures the wrenches, :mod:`rcerrt_ros.sim.gripper_world`).

The transforms are built here without ROS, so they are tested without ``tf2_msgs``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any

from rcerrt_ros.planning.scenario import Gripper

#: The frame of the gripper (the palm centre; x, y, theta of every configuration).
GRIPPER_FRAME = 'gripper'


@dataclass(frozen=True)
class PlanarTransform:
    """
    A transform in the plane: the pose of ``child`` in ``parent``.

    Attributes:
        parent: Parent frame id.
        child: Child frame id.
        x: Translation along the parent's x [m].
        y: Translation along the parent's y [m].
        theta: Rotation about z [rad].
    """

    parent: str
    child: str
    x: float
    y: float
    theta: float

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Return the rotation as ``(x, y, z, w)``."""
        return 0.0, 0.0, math.sin(self.theta / 2.0), math.cos(self.theta / 2.0)


def gripper_transform(pose: Sequence[float], world_frame: str) -> PlanarTransform:
    """``world -> gripper`` for the gripper at ``pose`` ``(x, y, theta)``."""
    x, y, theta = (float(v) for v in pose)
    return PlanarTransform(world_frame, GRIPPER_FRAME, x, y, theta)


def sensor_transforms(gripper: Gripper) -> list[PlanarTransform]:
    """``gripper -> <sensor>`` for every sensor of the gripper, in its order: the pad centroids."""
    return [PlanarTransform(GRIPPER_FRAME, sensor.name, float(sensor.origin[0]),
                            float(sensor.origin[1]), 0.0)
            for sensor in gripper.sensors]


def transform_message(transform: PlanarTransform, stamp: Any) -> Any:
    """
    Return the ``geometry_msgs/TransformStamped`` of ``transform`` at ``stamp``.

    ``builtin_interfaces/Time``.
    """
    from geometry_msgs.msg import TransformStamped

    message = TransformStamped()
    message.header.stamp = stamp
    message.header.frame_id = transform.parent
    message.child_frame_id = transform.child
    message.transform.translation.x = transform.x
    message.transform.translation.y = transform.y
    qx, qy, qz, qw = transform.quaternion
    message.transform.rotation.x, message.transform.rotation.y = qx, qy
    message.transform.rotation.z, message.transform.rotation.w = qz, qw
    return message
