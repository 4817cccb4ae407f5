"""
The friction solve of the contact projection, compiled with numba.

:meth:`Projection.with_friction <rcerrt_ros.planning.projection.Projection.with_friction>` solves
the pressed contacts of each particle again with Coulomb friction: one touching pair exactly
(:func:`~rcerrt_ros.planning.projection.coulomb_one_contact`), more by projected Gauss-Seidel
(:func:`~rcerrt_ros.planning.projection.friction_sweeps`). Written in numpy over the few pressed
particles of one sub-step, those loops cost about a millisecond per call in interpreter overhead,
about a third of the planner's time. :func:`press` runs the same arithmetic, in the same order,
as one compiled loop: its results equal the numpy functions' bit for bit (no fast-math, so no
fused or reordered operations), and the numpy functions stay the reference and the fallback.

Importing this module imports numba (about 0.3 s), so the projection imports it on its first
friction solve only. numba compiles on first use (a few seconds) and caches the machine code
beside this module (``cache=True``), so later processes load it; ``make install`` compiles it
once (:func:`warm_up`).
"""

from __future__ import annotations

import numba
import numpy as np

#: Compiled without fast-math (no fused or reordered operations), machine code cached on disk.
_jit = numba.njit(cache=True)


@_jit
def _one_contact(desired, jac, tangent, gap, mu, weight_inverse, out):
    """
    Solve one pressed contact with friction: ``coulomb_one_contact`` for one particle.

    Args:
        desired, jac, tangent, weight_inverse: ``(3,)`` the command, the normal and tangential
            rows and the inverse metric; ``gap`` and ``mu`` floats.
        out: ``(3,)`` receives the step when solved.

    Returns:
        ``(solved, normal impulse, tangential impulse)``.
    """
    sn0, sn1, sn2 = (jac[0] * weight_inverse[0], jac[1] * weight_inverse[1],
                     jac[2] * weight_inverse[2])
    st0, st1, st2 = (tangent[0] * weight_inverse[0], tangent[1] * weight_inverse[1],
                     tangent[2] * weight_inverse[2])
    a = jac[0] * sn0 + jac[1] * sn1 + jac[2] * sn2
    b = tangent[0] * sn0 + tangent[1] * sn1 + tangent[2] * sn2
    c = tangent[0] * st0 + tangent[1] * st1 + tangent[2] * st2
    closing = jac[0] * desired[0] + jac[1] * desired[1] + jac[2] * desired[2] + gap
    slip = tangent[0] * desired[0] + tangent[1] * desired[1] + tangent[2] * desired[2]
    determinant = max(a * c - b * b, 1e-300)
    lam = (b * slip - c * closing) / determinant
    rub = (b * closing - a * slip) / determinant
    solved = lam >= 0.0 and abs(rub) <= mu * lam
    if closing >= 0.0:
        # A contact the command leaves carries no impulse.
        lam, rub, solved = 0.0, 0.0, True
    for sign in (1.0, -1.0):
        if solved:
            break
        pivot = a + sign * mu * b
        sliding = -closing / (pivot if pivot > 1e-12 else 1.0)
        moving = slip + (b + sign * mu * c) * sliding
        if pivot > 1e-12 and sliding >= 0.0 and sign * moving <= 0.0:
            lam, rub, solved = sliding, sign * mu * sliding, True
    if solved:
        out[0] = desired[0] + sn0 * lam + st0 * rub
        out[1] = desired[1] + sn1 * lam + st1 * rub
        out[2] = desired[2] + sn2 * lam + st2 * rub
    return solved, lam, rub


@_jit
def _sweeps(step, jac, tangent, gap, active, mu, normal, tangential, weight_inverse, sweeps):
    """
    ``friction_sweeps`` on one batch: the same sweeps, stopping when all have converged.

    ``normal`` and ``tangential`` are updated in place; returns the ``(P, 3)`` steps.
    """
    count, slots = active.shape
    used = np.zeros(slots, dtype=np.bool_)
    inverse_n = np.zeros((count, slots))
    inverse_t = np.zeros((count, slots))
    scaled_n = np.empty((count, slots, 3))
    scaled_t = np.empty((count, slots, 3))
    for p in range(count):
        for k in range(slots):
            for i in range(3):
                scaled_n[p, k, i] = jac[p, k, i] * weight_inverse[i]
                scaled_t[p, k, i] = tangent[p, k, i] * weight_inverse[i]
            if active[p, k]:
                used[k] = True
                inverse_n[p, k] = 1.0 / max(jac[p, k, 0] * scaled_n[p, k, 0]
                                            + jac[p, k, 1] * scaled_n[p, k, 1]
                                            + jac[p, k, 2] * scaled_n[p, k, 2], 1e-12)
                inverse_t[p, k] = 1.0 / max(tangent[p, k, 0] * scaled_t[p, k, 0]
                                            + tangent[p, k, 1] * scaled_t[p, k, 1]
                                            + tangent[p, k, 2] * scaled_t[p, k, 2], 1e-12)
    result = step.copy()
    for _ in range(sweeps):
        change = 0.0
        for p in range(count):
            x, y, t = result[p, 0], result[p, 1], result[p, 2]
            for k in range(slots):
                if not used[k]:
                    continue
                lam = normal[p, k]
                updated = max(lam - (jac[p, k, 0] * x + jac[p, k, 1] * y + jac[p, k, 2] * t
                                     + gap[p, k]) * inverse_n[p, k], 0.0)
                moved = updated - lam
                x += scaled_n[p, k, 0] * moved
                y += scaled_n[p, k, 1] * moved
                t += scaled_n[p, k, 2] * moved
                normal[p, k] = updated
                bound = mu[p] * updated
                rub = tangential[p, k]
                held = min(max(rub - (tangent[p, k, 0] * x + tangent[p, k, 1] * y
                                      + tangent[p, k, 2] * t) * inverse_t[p, k], -bound), bound)
                moved = held - rub
                x += scaled_t[p, k, 0] * moved
                y += scaled_t[p, k, 1] * moved
                t += scaled_t[p, k, 2] * moved
                tangential[p, k] = held
            change = max(change, abs(x - result[p, 0]), abs(y - result[p, 1]),
                         abs(t - result[p, 2]))
            result[p, 0], result[p, 1], result[p, 2] = x, y, t
        if change < 1e-7:
            break
    return result


@_jit
def _press(desired, step, normal, tangential, jac, tangent, gaps, active, mu, pressed,
           weight_inverse, sweeps):
    """
    Solve the ``pressed`` particles with friction: :func:`press`.

    Returns:
        ``(R,)`` the particles left for the last frictionless projection and their ``(R, 3)``
        swept steps.
    """
    done = np.zeros(pressed.size, dtype=np.bool_)
    solved_step = np.empty(3)
    for i in range(pressed.size):
        p = pressed[i]
        slot, touching = -1, 0
        for k in range(active.shape[1]):
            if active[p, k]:
                touching += 1
                if slot < 0:
                    slot = k
        if touching != 1:
            continue
        solved, lam, rub = _one_contact(desired[p], jac[p, slot], tangent[p, slot],
                                        gaps[p, slot], mu[p], weight_inverse, solved_step)
        if solved:
            step[p, 0], step[p, 1], step[p, 2] = solved_step[0], solved_step[1], solved_step[2]
            normal[p, slot], tangential[p, slot] = lam, rub
            done[i] = True
    rest = pressed[~done]
    count, slots = rest.size, active.shape[1]
    # Gathered and scattered by loops: numba indexes with one integer array on one axis only.
    sub_step = np.empty((count, 3))
    sub_jac, sub_tangent = np.empty((count, slots, 3)), np.empty((count, slots, 3))
    sub_gaps, sub_mu = np.empty((count, slots)), np.empty(count)
    sub_active = np.empty((count, slots), dtype=np.bool_)
    lam, rub = np.empty((count, slots)), np.empty((count, slots))
    for i in range(count):
        p = rest[i]
        sub_step[i] = step[p]
        sub_jac[i], sub_tangent[i] = jac[p], tangent[p]
        sub_gaps[i], sub_active[i], sub_mu[i] = gaps[p], active[p], mu[p]
        lam[i], rub[i] = normal[p], tangential[p]
    swept = _sweeps(sub_step, sub_jac, sub_tangent, sub_gaps, sub_active, sub_mu, lam, rub,
                    weight_inverse, sweeps)
    for i in range(count):
        normal[rest[i]], tangential[rest[i]] = lam[i], rub[i]
    return rest, swept


def press(desired: np.ndarray, step: np.ndarray, normal: np.ndarray, tangential: np.ndarray,
          jac: np.ndarray, tangent: np.ndarray, gaps: np.ndarray, active: np.ndarray,
          mu: np.ndarray, pressed: np.ndarray, weight_inverse: np.ndarray,
          sweeps: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Solve the pressed particles with Coulomb friction, compiled.

    A particle with one touching slot is solved exactly where the closed form holds; its step and
    impulses are written into ``step``, ``normal`` and ``tangential``. The others are swept
    together by projected Gauss-Seidel from their frictionless step and impulses, which are
    updated in place; their steps still need the last frictionless projection of
    :meth:`Projection.with_friction <rcerrt_ros.planning.projection.Projection.with_friction>`.

    Args:
        desired: ``(P, 3)`` commanded steps.
        step: ``(P, 3)`` the frictionless steps, updated in place.
        normal, tangential: ``(P, K)`` the frictionless impulses and zeros, updated in place.
        jac, tangent: ``(P, K, 3)`` normal and tangential rows; ``gaps`` and ``active``
            ``(P, K)``.
        mu: ``(P,)`` friction coefficients.
        pressed: ``(N,)`` the particles to solve (pressing on a contact, friction above 0).
        weight_inverse: ``(3,)`` the inverse metric.
        sweeps: Most Gauss-Seidel sweeps.

    Returns:
        ``(R,)`` the swept particles (of ``pressed``) and their ``(R, 3)`` steps.
    """
    # One memory layout for every argument, so that numba compiles (and caches) one version.
    contiguous = [np.ascontiguousarray(array, dtype=dtype) for array, dtype in (
        (step, float), (normal, float), (tangential, float))]
    rest, swept = _press(np.ascontiguousarray(desired, dtype=float), *contiguous,
                         np.ascontiguousarray(jac, dtype=float),
                         np.ascontiguousarray(tangent, dtype=float),
                         np.ascontiguousarray(gaps, dtype=float),
                         np.ascontiguousarray(active, dtype=bool),
                         np.ascontiguousarray(mu, dtype=float),
                         np.ascontiguousarray(pressed, dtype=np.int64),
                         np.ascontiguousarray(weight_inverse, dtype=float), int(sweeps))
    for given, used in zip((step, normal, tangential), contiguous):
        if used is not given:
            given[...] = used
    return rest, swept


def warm_up() -> None:
    """Compile (or load from the cache) the solve, on a contact pressed from one side."""
    jac = np.array([[[0.0, 1.0, 0.1], [1.0, 0.0, 0.0]]])
    tangent = np.array([[[-1.0, 0.0, 0.0], [0.0, 1.0, 0.1]]])
    press(np.array([[0.01, -0.01, 0.0]]), np.zeros((1, 3)), np.array([[0.01, 0.0]]),
          np.zeros((1, 2)), jac, tangent, np.zeros((1, 2)), np.array([[True, True]]),
          np.array([0.3]), np.array([0]), np.array([1.0, 1.0, 4.0]), 8)
