"""The demo's DDS isolation: a free domain of its own unless the user chose one."""

from __future__ import annotations

import os

import pytest

from rcerrt_ros import dds_domain
from rcerrt_ros.cli.demo import _isolate_dds


def test_the_demo_picks_a_free_domain_and_localhost_discovery(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    described = _isolate_dds()
    picked = int(os.environ['ROS_DOMAIN_ID'])
    assert picked in dds_domain.DOMAIN_ID_RANGE and not dds_domain.domain_in_use(picked)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert f'ROS_DOMAIN_ID={picked} (a free one' in described


def test_the_demo_keeps_the_domain_and_range_the_user_set(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_DOMAIN_ID', '0')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    assert _isolate_dds() == 'ROS_DOMAIN_ID=0 (from the environment)'
    assert os.environ['ROS_DOMAIN_ID'] == '0'
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
