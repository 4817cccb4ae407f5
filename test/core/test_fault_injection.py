"""
Noise and spikes injected into synthetic wrench streams.

The detector's hysteresis and debounce hold (no ROS).
"""

from __future__ import annotations

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.fault_injection import (count_false_events, DisturbedForces,
                                                  execute_touch_down, SensorDisturbance)
from rcerrt_ros.planning.scenario import Scenario

#: The executor's defaults: on = the scenario's contact threshold (1 N), off 0.5 N, debounce 3.
DETECTOR = {'on_threshold': 1.0, 'off_threshold': 0.5, 'debounce': 3}
RATE = 200.0


def test_disturbance_fields_are_checked() -> None:
    with pytest.raises(ProblemError, match='noise_std'):
        SensorDisturbance(noise_std=-0.1)
    with pytest.raises(ProblemError, match='spike_rate'):
        SensorDisturbance(spike_rate=float('nan'))
    with pytest.raises(ProblemError, match='spike_width'):
        SensorDisturbance(spike_width=0)
    with pytest.raises(ProblemError, match='rate'):
        DisturbedForces(SensorDisturbance(), 0.0, np.random.default_rng(0))


def test_injected_noise_and_spikes_have_the_asked_statistics() -> None:
    disturbance = SensorDisturbance(noise_std=0.3, spike_rate=4.0, spike_magnitude=50.0,
                                    spike_width=2)
    samples = 200_000  # 1000 s at 200 Hz
    readings = DisturbedForces(disturbance, RATE,
                               np.random.default_rng(1)).apply(np.zeros((samples, 2)))
    spiked = np.hypot(readings[:, 0], readings[:, 1]) > 20.0
    assert readings[~spiked].std(axis=0) == pytest.approx([0.3, 0.3], rel=0.02)
    edges = np.diff(np.concatenate(([0], spiked.astype(int), [0])))
    # lengths of the runs of spiked samples
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert len(runs) == pytest.approx(4.0 * 1000, rel=0.05)
    assert runs.min() >= 2 and np.mean(runs == 2) > 0.95  # two samples each; a few overlap


def test_a_spike_started_at_the_end_of_a_block_goes_on_in_the_next() -> None:
    # a start every sample
    disturbance = SensorDisturbance(spike_rate=RATE, spike_magnitude=10.0, spike_width=3)
    stream = DisturbedForces(disturbance, RATE, np.random.default_rng(0))
    first = stream.apply(np.zeros((1, 2)))
    second = stream.apply(np.zeros((1, 2)))
    assert np.hypot(
        *first[0]) == pytest.approx(10.0) and np.hypot(*second[0]) == pytest.approx(10.0)
    quiet = DisturbedForces(SensorDisturbance(spike_rate=1.0, spike_magnitude=10.0, spike_width=3),
                            RATE,
                            np.random.default_rng(0))
    one_by_one = np.vstack([quiet.apply(np.zeros((1, 2))) for _ in range(4000)])
    spiked = np.flatnonzero(np.hypot(one_by_one[:, 0], one_by_one[:, 1]) > 5.0)
    # whole spikes of three samples across the calls
    assert len(spiked) > 0 and len(spiked) % 3 == 0


def test_regular_spikes_come_exactly_at_the_rate_across_blocks() -> None:
    disturbance = SensorDisturbance(spike_rate=5.0, spike_magnitude=20.0, regular_spikes=True)
    stream = DisturbedForces(disturbance, RATE, np.random.default_rng(3))
    # 14 s in blocks of 7
    readings = np.vstack([stream.apply(np.zeros((7, 2))) for _ in range(400)])
    starts = np.flatnonzero(np.hypot(readings[:, 0], readings[:, 1]) > 10.0)
    assert len(starts) == 70 and set(np.diff(starts)) == {40}


@pytest.mark.parametrize('noise', [0.0, 0.1, 0.2, 0.3])
def test_noise_up_to_0_3_n_makes_no_false_event_in_a_minute_free_or_pressed(scenario: Scenario,
                                                                            noise: float) -> None:
    sensor = scenario.gripper.sensors[0]
    disturbance = SensorDisturbance(noise_std=noise)
    free, _ = count_false_events(sensor, (0.0, 0.0), disturbance, 60.0, seed=2,
                                 detector_options=DETECTOR)
    pressed, events = count_false_events(sensor, (0.0, 2.3), disturbance, 60.0, seed=2,
                                         detector_options=DETECTOR)
    assert (free, pressed) == (0, 0)
    assert events[0].side == 'tip' and events[0].in_contact  # the true contact is sensed


def test_noise_beyond_the_hysteresis_gap_does_make_false_events(scenario: Scenario) -> None:
    # The check can fail: at 0.6 N std a free pad exceeds 1 N three samples running now and then.
    sensor = scenario.gripper.sensors[0]
    false, _ = count_false_events(sensor, (0.0, 0.0), SensorDisturbance(noise_std=0.6), 60.0,
                                  seed=2,
                                  detector_options=DETECTOR)
    assert false > 10


@pytest.mark.parametrize('force', [(0.0, 0.0), (0.0, 2.3), (0.0, 10.0)])
def test_single_and_double_sample_spikes_are_debounced(scenario: Scenario,
                                                       force: tuple[float, float]) -> None:
    sensor = scenario.gripper.sensors[1]
    single = SensorDisturbance(noise_std=0.05, spike_rate=5.0, spike_magnitude=50.0, spike_width=1)
    false, _ = count_false_events(sensor, force, single, 120.0, seed=3, detector_options=DETECTOR)
    assert false == 0
    # Two-sample spikes pass unless two of them follow each other (a run of three or more):
    # at 0.5 spikes per second that has not happened in these two minutes.
    double = SensorDisturbance(noise_std=0.05, spike_rate=0.5, spike_magnitude=50.0, spike_width=2)
    false, _ = count_false_events(sensor, force, double, 120.0, seed=3, detector_options=DETECTOR)
    assert false == 0


def test_spikes_as_long_as_the_debounce_are_events(scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[0]
    triple = SensorDisturbance(spike_rate=1.0, spike_magnitude=50.0, spike_width=3)
    false, events = count_false_events(sensor, (0.0, 0.0), triple, 60.0, seed=4,
                                       detector_options=DETECTOR)
    assert false > 60  # about one made and one lost per spike


def test_touch_down_takes_the_true_branch_under_noise_and_spikes(scenario: Scenario) -> None:
    config = ExecutorConfig.from_scenario(scenario)
    disturbance = SensorDisturbance(noise_std=0.3, spike_rate=5.0, spike_magnitude=20.0,
                                    spike_width=1)
    for seed in range(10):
        result = execute_touch_down(scenario.gripper.sensors, disturbance, config, seed=seed,
                                    detector_options=DETECTOR)
        assert result.correct, (seed, result.executor.error_msg)
        assert result.executor.branches_taken[0].startswith('node 0 -> 1 on left_fingertip.tip')
        (made,) = result.events  # the left tip, once; nothing on the right pad
        assert (made.sensor, made.side, made.in_contact) == ('left_fingertip', 'tip', True)
        normal = result.executor.primitive_results[-1].normals['left_fingertip']
        assert np.degrees(np.arccos(np.clip(normal[1], -1.0, 1.0))) < 15.0  # no spike in it


def test_touch_down_under_noise_beyond_the_hysteresis_gap_goes_wrong(scenario: Scenario) -> None:
    # The check can fail: at 0.7 N std false contacts stop the move early (no branch matches)
    # or even select the right-tip branch. The benchmark measures where this starts.
    config = ExecutorConfig.from_scenario(scenario)
    results = [execute_touch_down(scenario.gripper.sensors, SensorDisturbance(noise_std=0.7),
                                  config, seed=seed,
                                  detector_options=DETECTOR) for seed in range(5)]
    assert not any(r.correct for r in results)
    assert {r.outcome for r in results} <= {'wrong branch', 'early stop', 'NO_MATCHING_BRANCH'}
