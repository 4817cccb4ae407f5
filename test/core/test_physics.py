"""Tests of the named physics settings of the simulator (no ROS needed)."""

from __future__ import annotations

import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.sim.physics import (DEFAULT_PHYSICS, parse_physics, PhysicsSettings, PRESETS,
                                    TORQUE_NOISE_ARM)


def test_the_presets_are_the_documented_ones() -> None:
    assert DEFAULT_PHYSICS == 'realistic'
    expected = {'realistic': ('damper', 0.3, 0.05), 'model': ('damper', 0.0, 0.0),
                'friction': ('damper', 0.3, 0.0),
                'stiff': ('joints', 0.1, 0.0), 'rough': ('joints', 0.5, 0.1)}
    assert {name: (p.tracking, p.friction, p.noise) for name, p in PRESETS.items()} == expected
    assert PRESETS['rough'].noise_std == (0.1, 0.1, pytest.approx(0.1 * TORQUE_NOISE_ARM))
    # The default is not the planner's model: it has friction and noise.
    assert PRESETS[DEFAULT_PHYSICS].friction > 0.0 and PRESETS[DEFAULT_PHYSICS].noise > 0.0


@pytest.mark.parametrize('text, expected', [
    ('', PRESETS['realistic']),
    (None, PRESETS['realistic']),
    ('rough', PRESETS['rough']),
    ('  stiff , friction=0.4 ', PhysicsSettings('stiff', 'joints', 0.4)),
    ('friction=0.2', PhysicsSettings('realistic', 'damper', 0.2, 0.05, 0.05 * TORQUE_NOISE_ARM)),
    ('model,noise=0.1', PhysicsSettings('model', 'damper', 0.0, 0.1, 0.1 * TORQUE_NOISE_ARM)),
    ('model,noise=0.1,torque_noise=0.01', PhysicsSettings('model', 'damper', 0.0, 0.1, 0.01)),
    ('model,tracking=joints', PhysicsSettings('model', 'joints', 0.0)),
])
def test_a_setting_is_a_preset_with_overrides(text: str | None, expected: PhysicsSettings) -> None:
    settings = parse_physics(text)
    assert settings == expected
    assert parse_physics(settings.spec) == settings
    assert parse_physics(settings) is settings


def test_the_spec_of_a_preset_is_its_name() -> None:
    assert parse_physics('rough').spec == 'rough'
    assert parse_physics('rough,friction=0.4').spec == 'rough,friction=0.4'


@pytest.mark.parametrize('text, field, words', [
    ('slippery', 'physics', "unknown physics preset 'slippery'"),
    ('model,mu=0.3', 'physics', "unknown key 'mu'"),
    ('model,friction=-1', 'physics.friction', 'must be a finite number >= 0'),
    ('model,friction=lots', 'physics.friction', 'must be a number'),
    ('model,tracking=teleport', 'physics.tracking', 'must be one of joints, damper'),
    ('model,noise=nan', 'physics.noise', 'must be a finite number >= 0'),
])
def test_bad_settings_name_the_field(text: str, field: str, words: str) -> None:
    with pytest.raises(ProblemError) as caught:
        parse_physics(text)
    assert caught.value.field == field and words in str(caught.value)
