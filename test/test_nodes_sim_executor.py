"""Over DDS: the gripper_sim and executor nodes as installed executables, and the launch file.

Every node runs as a subprocess under the harness (own domain, localhost discovery, reaped at
teardown); waits are bounded polls of a condition, never fixed sleeps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import ros_harness

#: A start with the left pad 5 cm above the floor (pad bottoms at y - 0.757 and y - 0.734),
#: clear of the walls and of the object.
NEAR_FLOOR = (-0.9, -1.693, 0.0)


def _pose_args(pose: tuple[float, float, float]) -> str:
    return 'start_pose:=[' + ', '.join(f'{v:.6f}' for v in pose) + ']'


def _yaw(message: Any) -> float:
    q = message.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def _pose(message: Any) -> tuple[float, float, float]:
    return (message.pose.position.x, message.pose.position.y, _yaw(message))


class _Latest:
    """A subscription callback keeping the latest message, a count and optionally a history.

    Args:
        keep: Extracts the value of a message to append to :attr:`history`; None keeps none.
    """

    def __init__(self, keep: Callable[[Any], Any] | None = None) -> None:
        self.message: Any = None
        self.count = 0
        self.history: list[Any] = []
        self._keep = keep

    def __call__(self, message: Any) -> None:
        self.message = message
        self.count += 1
        if self._keep is not None:
            self.history.append(self._keep(message))


# ---------------------------------------------------------------------------------------------- gripper_sim

def test_gripper_sim_publishes_both_wrenches_at_least_at_100_hz(start_node, ros_node, record_property) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    sim = start_node('gripper_sim', ros_args=['-p', _pose_args(NEAR_FLOOR)])
    latest = {side: _Latest() for side in ('left', 'right')}
    for side, callback in latest.items():
        ros_node.create_subscription(WrenchStamped, f'/gripper/{side}_fingertip/wrench', callback,
                                     qos_profile_sensor_data)
    ros_harness.spin_until(ros_node, lambda: all(c.count > 10 for c in latest.values()), timeout=20,
                           process=sim, what='wrench messages on both sensors')
    counts = {side: c.count for side, c in latest.items()}
    started = time.monotonic()
    ros_harness.spin_until(ros_node, lambda: time.monotonic() - started >= 1.0, timeout=5, process=sim,
                           what='a 1 s measuring window')
    elapsed = time.monotonic() - started
    rates = {side: (c.count - counts[side]) / elapsed for side, c in latest.items()}
    record_property('wrench_rates_hz', rates)
    assert all(100.0 <= rate <= 260.0 for rate in rates.values()), rates  # 200 Hz configured
    for side, c in latest.items():
        assert c.message.header.frame_id == f'{side}_fingertip'
        assert c.message.wrench.force.z == 0.0 and c.message.wrench.torque.x == 0.0
    # Free in the air: no force on the pads (noise and bias default to zero).
    assert all(abs(c.message.wrench.force.x) + abs(c.message.wrench.force.y) < 1e-9 for c in latest.values())


def test_gripper_sim_moves_on_cmd_vel_and_stops_after_the_command_timeout(start_node, ros_node) -> None:
    from geometry_msgs.msg import PoseStamped, Twist

    sim = start_node('gripper_sim', ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'command_timeout:=0.2'])
    truth = _Latest(keep=lambda message: message.pose.position.x)
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    start = ros_harness.spin_until(ros_node, lambda: truth.message, timeout=20, process=sim, what='ground truth')
    assert start.header.frame_id == 'world'
    assert _pose(start) == pytest.approx(NEAR_FLOOR, abs=1e-9)
    ros_harness.spin_until(ros_node, lambda: publisher.get_subscription_count() > 0, timeout=20, process=sim,
                           what='gripper_sim subscribed to /gripper/cmd_vel')
    twist = Twist()
    twist.linear.x = 0.1
    publisher.publish(twist)  # one command only: the 0.2 s timeout must stop it
    ros_harness.spin_until(ros_node, lambda: truth.message.pose.position.x > NEAR_FLOOR[0] + 0.01, timeout=10,
                           process=sim, what='the gripper moving along +x')

    def stopped() -> bool:
        recent = truth.history[-5:]
        return len(recent) == 5 and max(recent) - min(recent) < 1e-6

    ros_harness.spin_until(ros_node, stopped, timeout=10, process=sim, what='the gripper stopping')
    moved = truth.message.pose.position.x - NEAR_FLOOR[0]
    assert 0.01 < moved < 0.05  # 0.2 s at 0.1 m/s, plus the tracking lag: about 2 cm
    assert truth.message.pose.position.y == pytest.approx(NEAR_FLOOR[1], abs=1e-3)


def test_gripper_sim_reset_draws_successive_starts_and_start_pose_teleports(start_node, ros_node) -> None:
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    sim = start_node('gripper_sim', ros_args=['-p', 'seed:=7'])
    truth = _Latest()
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    reset = ros_node.create_client(Trigger, '/gripper/reset')
    ros_harness.wait_for_service(ros_node, reset, timeout=20, process=sim)
    poses = [_pose(ros_harness.spin_until(ros_node, lambda: truth.message, timeout=20, process=sim))]
    for _ in range(2):
        response = ros_harness.call_service(ros_node, reset, Trigger.Request(), process=sim)
        assert response.success, response.message
        assert 'drawn from the belief' in response.message
        count = truth.count
        ros_harness.spin_until(ros_node, lambda: truth.count > count, timeout=10, process=sim)
        poses.append(_pose(truth.message))
    # Grasp belief: mean (0, -0.55, 0), std (0.01, 0.01, 0.7), truncated at 2 std.
    for x, y, theta in poses:
        assert abs(x) <= 0.02 + 1e-9 and abs(y + 0.55) <= 0.02 + 1e-9 and abs(theta) <= 1.4 + 1e-9
    assert len({round(p[2], 9) for p in poses}) == 3, poses  # successive draws differ

    set_parameters = ros_node.create_client(SetParameters, '/gripper_sim/set_parameters')
    ros_harness.wait_for_service(ros_node, set_parameters, timeout=20, process=sim)

    def set_start(pose: tuple[float, float, float]) -> Any:
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=list(pose))
        request = SetParameters.Request(parameters=[Parameter(name='start_pose', value=value)])
        return ros_harness.call_service(ros_node, set_parameters, request, process=sim).results[0]

    in_floor = (0.9, -2.3, 0.0)
    result = set_start(in_floor)
    assert not result.successful and 'collision' in result.reason
    result = set_start(NEAR_FLOOR)
    assert result.successful, result.reason
    ros_harness.spin_until(ros_node, lambda: _pose(truth.message) == pytest.approx(NEAR_FLOOR, abs=1e-9),
                           timeout=10, process=sim, what='ground truth at start_pose')
    response = ros_harness.call_service(ros_node, reset, Trigger.Request(), process=sim)
    assert response.success and '(start_pose)' in response.message, response.message
