"""The gripper's TF frames as plain data and as TransformStamped (no tf2_msgs needed)."""

import math

import pytest
from rcerrt_ros.nodes.frames import (GRIPPER_FRAME, gripper_transform, sensor_transforms,
                                     transform_message)
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path


def test_sensor_frames_sit_at_the_pad_centroids_with_the_gripper_axes():
    gripper = load_scenario(resolve_scenario_path('grasp')).gripper
    transforms = sensor_transforms(gripper)
    assert [(t.parent, t.child) for t in transforms] == [(GRIPPER_FRAME, 'left_fingertip'),
                                                         (GRIPPER_FRAME, 'right_fingertip')]
    left, right = transforms
    # config/grasp.yaml: left pad box centre (-0.370, -0.711), right (0.371, -0.688).
    assert (left.x, left.y, left.theta) == pytest.approx((-0.370, -0.711, 0.0), abs=1e-9)
    assert (right.x, right.y, right.theta) == pytest.approx((0.371, -0.688, 0.0), abs=1e-9)


def test_the_gripper_transform_is_the_pose_in_world():
    transform = gripper_transform((0.1, -0.55, math.pi / 2), 'world')
    assert (transform.parent, transform.child) == ('world', GRIPPER_FRAME)
    assert transform.quaternion == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))


def test_transform_message_carries_frames_translation_and_rotation():
    from builtin_interfaces.msg import Time

    message = transform_message(gripper_transform((0.1, -0.55, -0.3), 'world'),
                                Time(sec=3, nanosec=5))
    assert (message.header.frame_id, message.child_frame_id) == ('world', GRIPPER_FRAME)
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (3, 5)
    translation, rotation = message.transform.translation, message.transform.rotation
    assert (translation.x, translation.y, translation.z) == pytest.approx((0.1, -0.55, 0.0))
    assert (rotation.x, rotation.y, rotation.z,
            rotation.w) == pytest.approx((0.0, 0.0, math.sin(-0.15), math.cos(-0.15)))
