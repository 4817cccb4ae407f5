"""
Named physics settings of the pymunk simulator that judges plans (no ROS).

A plan is judged in a world that is not the planner's own model. The default, ``realistic``, has
Coulomb friction 0.3 between the gripper and the world, the compliant ``damper`` tracking of a
gripper under impedance control (see :mod:`rcerrt_ros.sim.gripper_world`), and sensor noise of
0.05 N per force component. ``model``, the frictionless, noise-free damper, reproduces the
planner's model of a scenario that plans without friction (``model_friction: 0``) and is meant
for diagnosis only; ``friction`` is the damper with the friction that ``grasp``'s planner
assumes on average.

=============  =========  ========  ================  =============================================
preset         tracking   friction  noise [N, N m]    what it checks
=============  =========  ========  ================  =============================================
``realistic``  damper     0.3       0.05, 0.0025      the default of every execution
``model``      damper     0.0       0, 0              the frictionless model (diagnosis only)
``friction``   damper     0.3       0, 0              friction alone
``stiff``      joints     0.1       0, 0              stiff velocity tracking, bounded force
``rough``      joints     0.5       0.1, 0.005        high friction, stiff tracking, noisy sensors
=============  =========  ========  ================  =============================================

A setting is written ``NAME`` or ``NAME,key=value,...`` (or ``key=value,...`` on top of the
default), with the keys ``tracking``, ``friction``, ``noise`` (force std [N]) and ``torque_noise``
(torque std [N m]; with ``noise`` alone it follows as ``noise`` times :data:`TORQUE_NOISE_ARM`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any

from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.sim.gripper_world import TRACKING_MODES

#: Lever arm [m] that turns a force noise into the torque noise of a preset (half a pad's width).
TORQUE_NOISE_ARM = 0.05


@dataclass(frozen=True)
class PhysicsSettings:
    """
    How the simulator that executes a plan behaves.

    Attributes:
        name: The preset it starts from.
        tracking: ``damper`` or ``joints`` (:class:`~rcerrt_ros.sim.gripper_world.GripperWorld`).
        friction: Coulomb friction coefficient between the gripper and the world.
        noise: Sensor noise std of each force component [N].
        torque_noise: Sensor noise std of the torque [N m].
    """

    name: str
    tracking: str
    friction: float
    noise: float = 0.0
    torque_noise: float = 0.0

    @property
    def noise_std(self) -> tuple[float, float, float]:
        """Return the sensor noise std ``(fx, fy, tz)`` of :class:`GripperWorld`."""
        return (self.noise, self.noise, self.torque_noise)

    @property
    def spec(self) -> str:
        """
        Return the setting as text that :func:`parse_physics` reads back.

        The preset's name where equal.
        """
        preset = PRESETS.get(self.name)
        if preset == self:
            return self.name
        changed = [f'{key}={getattr(self, key)}'
                   for key in ('tracking', 'friction', 'noise', 'torque_noise')
                   if preset is None or getattr(preset, key) != getattr(self, key)]
        return ','.join([self.name] + changed)


def _noisy(name: str, tracking: str, friction: float, noise: float) -> PhysicsSettings:
    return PhysicsSettings(name, tracking, friction, noise, noise * TORQUE_NOISE_ARM)


#: The named settings (see the module docstring).
PRESETS: dict[str, PhysicsSettings] = {
    'realistic': _noisy('realistic', 'damper', 0.3, 0.05),
    'model': _noisy('model', 'damper', 0.0, 0.0),
    'friction': _noisy('friction', 'damper', 0.3, 0.0),
    'stiff': _noisy('stiff', 'joints', 0.1, 0.0),
    'rough': _noisy('rough', 'joints', 0.5, 0.1),
}
#: The setting every execution uses unless told otherwise.
DEFAULT_PHYSICS = 'realistic'


def parse_physics(spec: 'str | PhysicsSettings | None', field: str = 'physics') -> PhysicsSettings:
    """
    Read a physics setting: a preset name, optionally followed by ``,key=value`` overrides.

    Args:
        spec: ``realistic``, ``rough,friction=0.4``, ``friction=0.2`` (on top of the default), a
            :class:`PhysicsSettings` (returned as is), or None/empty for the default.
        field: The name errors give the setting.

    Raises:
        ProblemError: naming the unknown preset or key, or the bad value.
    """
    if isinstance(spec, PhysicsSettings):
        return spec
    parts = [part.strip() for part in (spec or '').split(',') if part.strip()]
    name = DEFAULT_PHYSICS
    if parts and '=' not in parts[0]:
        name = parts.pop(0)
    if name not in PRESETS:
        raise ProblemError(field,
                           f'unknown physics preset {name!r} (presets: {", ".join(PRESETS)})')
    settings = PRESETS[name]
    values: dict[str, Any] = {}
    for part in parts:
        key, _, text = part.partition('=')
        key = key.strip()
        values[key] = _value(key, text.strip(), field)
    if 'noise' in values and 'torque_noise' not in values:
        values['torque_noise'] = values['noise'] * TORQUE_NOISE_ARM
    return replace(settings, **values)


def _value(key: str, text: str, field: str) -> Any:
    """One override's value, checked."""
    if key == 'tracking':
        if text not in TRACKING_MODES:
            raise ProblemError(f'{field}.tracking',
                               f'must be one of {", ".join(TRACKING_MODES)}, got {text!r}')
        return text
    if key not in ('friction', 'noise', 'torque_noise'):
        raise ProblemError(field,
                           f'unknown key {key!r} (keys: tracking, friction, noise, torque_noise)')
    try:
        number = float(text)
    except ValueError:
        raise ProblemError(f'{field}.{key}', f'must be a number, got {text!r}') from None
    if not math.isfinite(number) or number < 0.0:
        raise ProblemError(f'{field}.{key}', f'must be a finite number >= 0, got {text!r}')
    return number
