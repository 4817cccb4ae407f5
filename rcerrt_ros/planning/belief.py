"""Particle beliefs: sampling the start belief and summarising particle sets."""

from __future__ import annotations

import numpy as np
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.scenario import BeliefSpec, World


def sample_truncated_gaussian(spec: BeliefSpec, count: int,
                              rng: np.random.Generator) -> np.ndarray:
    """
    Draw ``count`` configurations from ``N(mean, diag(std^2))`` truncated at ``truncation`` sigma.

    Components beyond the truncation are redrawn (not clipped), as in CERRT. With ``spec.axes``
    the standard deviations are along those principal axes (a full covariance).
    """
    samples = rng.standard_normal((count, 3))
    outside = np.abs(samples) > spec.truncation
    while np.any(outside):
        samples[outside] = rng.standard_normal(int(outside.sum()))
        outside = np.abs(samples) > spec.truncation
    offsets = samples * spec.std
    if spec.axes is not None:
        offsets = offsets @ spec.axes.T
    return spec.mean + offsets


def sample_gaussian(mean: np.ndarray, covariance: np.ndarray, count: int, truncation: float,
                    rng: np.random.Generator) -> np.ndarray:
    """
    Draw ``count`` configurations from ``N(mean, covariance)`` truncated at ``truncation`` sigma.

    The truncation applies per axis of the covariance's eigenbasis (components beyond it are
    redrawn, as in :func:`sample_truncated_gaussian`); theta is wrapped to ``[-pi, pi)``.

    Args:
        mean: ``(3,)`` mean configuration.
        covariance: ``(3, 3)`` symmetric positive semi-definite covariance.
        count: Number of samples.
        truncation: Truncation [standard deviations].
        rng: Random generator.
    """
    eigenvalues, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float))
    spec = BeliefSpec(np.zeros(3), np.sqrt(np.maximum(eigenvalues, 0.0)), count, truncation)
    samples = np.asarray(mean, dtype=float) + sample_truncated_gaussian(spec, count,
                                                                        rng) @ vectors.T
    samples[:, 2] = wrap_angle(samples[:, 2])
    return samples


def sample_start_particles(model: ContactModel, spec: BeliefSpec, rng: np.random.Generator,
                           count: int | None = None,
                           attempts_per_particle: int = 50) -> np.ndarray:
    """
    Sample collision-free start particles.

    Args:
        model: Contact model used to reject colliding samples.
        spec: The start belief.
        rng: Random generator.
        count: Number of particles (``spec.particles`` when None).
        attempts_per_particle: Give up after this many draws per wanted particle.

    Raises:
        ProblemError: (``INVALID_START``) when too few collision-free samples can be drawn.
    """
    wanted = spec.particles if count is None else count
    accepted: list[np.ndarray] = []
    drawn = 0
    while sum(len(a) for a in accepted) < wanted:
        if drawn >= attempts_per_particle * wanted:
            have = sum(len(a) for a in accepted)
            raise ProblemError('start', f'only {have} of {drawn} samples around '
                                        f'{spec.mean.tolist()} are collision-free and inside the '
                                        'world; the start belief lies (mostly) in collision or '
                                        'outside', 'INVALID_START')
        batch = sample_truncated_gaussian(spec, max(wanted, 16), rng)
        drawn += len(batch)
        inside = np.all((batch[:, :2] >= model.scenario.world.bounds_min)
                        & (batch[:, :2] <= model.scenario.world.bounds_max), axis=1)
        accepted.append(batch[inside & ~model.in_collision(batch)])
    particles = np.concatenate(accepted)[:wanted]
    particles[:, 2] = wrap_angle(particles[:, 2])
    return particles


def validate_particles(model: ContactModel, world: World, particles: np.ndarray,
                       field: str = 'start') -> None:
    """
    Check explicit particles: finite, inside the world bounds and collision-free.

    Raises:
        ProblemError: (``INVALID_START``) naming the first offending particle.
    """
    if particles.ndim != 2 or particles.shape[1] != 3 or len(particles) == 0:
        raise ProblemError(f'{field}.particles', 'expected a non-empty list of (x, y, theta)',
                           'INVALID_START')
    bad = np.nonzero(~np.all(np.isfinite(particles), axis=1))[0]
    if bad.size:
        raise ProblemError(f'{field}.particles[{bad[0]}]', 'not a finite configuration',
                           'INVALID_START')
    outside = np.nonzero(np.any(particles[:, :2] < world.bounds_min, axis=1)
                         | np.any(particles[:, :2] > world.bounds_max, axis=1))[0]
    if outside.size:
        raise ProblemError(f'{field}.particles[{outside[0]}]',
                           f'{particles[outside[0]].tolist()} lies outside the world '
                           'bounds', 'INVALID_START')
    colliding = np.nonzero(model.in_collision(particles, margin=model.tolerance))[0]
    if colliding.size:
        raise ProblemError(f'{field}.particles[{colliding[0]}]',
                           f'{particles[colliding[0]].tolist()} is in collision with the '
                           'world', 'INVALID_START')


def circular_mean(theta: np.ndarray) -> float:
    """Mean angle [rad]."""
    return float(np.arctan2(np.mean(np.sin(theta)), np.mean(np.cos(theta))))


def belief_mean(particles: np.ndarray) -> np.ndarray:
    """Mean configuration, with the angle averaged on the circle."""
    mean = particles.mean(axis=0)
    mean[2] = circular_mean(particles[:, 2])
    return mean


def belief_covariance(particles: np.ndarray) -> np.ndarray:
    """3x3 covariance, angles taken relative to the circular mean."""
    centred = particles - belief_mean(particles)
    centred[:, 2] = wrap_angle(centred[:, 2])
    if len(particles) < 2:
        return np.zeros((3, 3))
    return centred.T @ centred / (len(particles) - 1)


class ParticleStatistics:
    """Mixin: ``mean`` and ``covariance`` of an object's ``particles`` (``(N, 3)``)."""

    particles: np.ndarray

    @property
    def mean(self) -> np.ndarray:
        """Mean configuration."""
        return belief_mean(self.particles)

    @property
    def covariance(self) -> np.ndarray:
        """3x3 covariance."""
        return belief_covariance(self.particles)
