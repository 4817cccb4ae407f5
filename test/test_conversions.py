"""Message conversions of the nodes (rcerrt_ros.nodes.conversions) that need no running node."""

from __future__ import annotations

import math

from geometry_msgs.msg import Quaternion
import numpy as np
import pytest
from rcerrt_ros.nodes.conversions import array_to_configuration, configuration_values, planar_yaw


@pytest.mark.parametrize('theta',
                         [0.0, 0.3, -0.3, 3.0, -3.0, 2.0 * math.pi - 0.015, -2.0 * math.pi + 0.2,
                          4.0 * math.pi + 1.0, 7.5])
def test_planar_yaw_wraps_a_continuous_angle(theta: float) -> None:
    # As gripper_sim writes its (continuous) angle: z = sin(theta / 2), w = cos(theta / 2).
    yaw = planar_yaw(Quaternion(z=math.sin(theta / 2.0), w=math.cos(theta / 2.0)))
    assert -math.pi <= yaw <= math.pi
    assert math.cos(yaw) == pytest.approx(math.cos(theta), abs=1e-12)
    assert math.sin(yaw) == pytest.approx(math.sin(theta), abs=1e-12)


def test_planar_yaw_of_a_turned_pose_near_zero_is_near_zero() -> None:
    # 6.268 rad (a turn off -0.015) was read back as 6.268 by 2 atan2(z, w) and missed the goal's
    # angle.
    theta = 6.268
    quaternion = Quaternion(z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))
    assert planar_yaw(quaternion) == pytest.approx(theta - 2.0 * math.pi, abs=1e-12)


def test_configuration_round_trip() -> None:
    values = np.array([0.25, -1.5, 2.75])
    assert configuration_values(array_to_configuration(values)) == pytest.approx(list(values))
