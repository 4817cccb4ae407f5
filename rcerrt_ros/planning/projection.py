"""
The forward model's contact projection: a commanded step projected onto the touching contacts.

With ``W = diag(1, 1, rho^2)`` the C-space metric and ``J_i d >= -g_i`` a row per touching pair
(see :mod:`rcerrt_ros.planning.forward_model`), :meth:`Projection.solve` finds the step ``d``
closest to the command ``u`` in ``W`` exactly, by trying every set of up to three active rows at
once (:mod:`rcerrt_ros.planning.small_systems` solves their 3x3 systems in one batch), with
projected Gauss-Seidel as the fallback for degenerate sets. :meth:`Projection.with_friction` adds
Coulomb friction: each row's tangential impulse bounded by ``mu`` times its normal one, solved
exactly where one pair touches (:func:`coulomb_one_contact`) and by projected Gauss-Seidel over
both kinds of rows (:func:`friction_sweeps`) where more do.

Everything is vectorised over particles; the loops run over the few constraint slots and sweeps.
The friction solve of the pressed particles also runs compiled
(:mod:`~rcerrt_ros.planning.compiled_friction`, where numba is installed) with the same results.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import functools
import importlib.util
import logging

import numpy as np
from rcerrt_ros.exceptions import RcerrtError
from rcerrt_ros.planning.small_systems import (active_sets, adjugates, cramer, set_entries,
                                               set_positions)

#: Whether numba is installed: the friction solve then runs compiled
#: (:mod:`~rcerrt_ros.planning.compiled_friction`, imported on first use).
NUMBA_INSTALLED = importlib.util.find_spec('numba') is not None
_LOG = logging.getLogger(__name__)
#: Projected Gauss-Seidel sweeps of the projection with friction where several pairs touch (after
#: its exact frictionless start, which already holds the normal impulses of most contacts).
FRICTION_SWEEPS = 8


@dataclass
class ContactRows:
    """
    The touching pairs of particles packed as the projection's constraint rows.

    Each particle has ``K`` slots (deepest contact first, at most ``max_constraints``); the flat
    fields list the used slots, one per row.

    Attributes:
        jac: ``(P, K, 3)`` the rows ``[n, r x n]``; ``gaps`` ``(P, K)`` their gaps [m];
            ``active`` ``(P, K)`` which slots hold a row.
        particle, slot: ``(C,)`` the particle and slot of each used row.
        kind_b, vertex, edge, shape: ``(C,)`` its pair: a world vertex on a gripper edge (else a
            gripper vertex on a world edge), the vertex, the edge and the gripper shape.
    """

    jac: np.ndarray
    gaps: np.ndarray
    active: np.ndarray
    particle: np.ndarray
    slot: np.ndarray
    kind_b: np.ndarray
    vertex: np.ndarray
    edge: np.ndarray
    shape: np.ndarray
    #: ``(P, K, 3)`` each row's tangential row ``[t, r x t]`` (``t`` the normal turned by +90
    #: degrees): the contact point's slip along the surface per unit of step, for friction.
    tangent: np.ndarray
    #: The enumeration's parts that depend on the rows only, once computed
    #: (:meth:`Projection.factor_of`).
    factor: '_Factor | None' = None


@dataclass
class _Factor:
    """
    What the active-set enumeration of :meth:`Projection.solve` needs of the rows.

    It needs the rows alone (not the command or the gaps), for every particle and candidate set.

    Attributes:
        slots: The number of constraint slots.
        subsets: ``(M, 3)`` slot indices of the candidate sets, padded with the two dummy slots.
        scaled: ``(P, M, 3, 3)`` the sets' rows scaled by the inverse metric (dummy rows zero).
        adjugate: ``(P, M, 3, 3)`` adjugates of the sets' Gram matrices (identity-padded).
        safe: ``(P, M)`` their determinants, 1 where singular.
        usable: ``(P, M)`` whether they are regular and every slot of the set holds a constraint.
    """

    slots: int
    subsets: np.ndarray
    scaled: np.ndarray
    adjugate: np.ndarray
    safe: np.ndarray
    usable: np.ndarray

    def take(self, index: np.ndarray, slots: int | None = None) -> '_Factor':
        """
        Return the factor of the particles ``index`` with ``slots`` (at least 2).

        Their rows are cut to that many slots (every row beyond them inactive for these particles).

        The candidate sets of fewer slots are among those of more, with the dummy slots renumbered,
        and their Gram submatrices are the same: their parts are gathered, not computed again.
        """
        if slots is None or slots == self.slots:
            return _Factor(self.slots, self.subsets, self.scaled[index], self.adjugate[index],
                           self.safe[index],
                           self.usable[index])
        sets = set_positions(self.slots, slots)
        index = index[:, None]
        return _Factor(slots, active_sets(slots), self.scaled[index, sets],
                       self.adjugate[index, sets],
                       self.safe[index, sets], self.usable[index, sets])


class Projection:
    """
    The projection of commanded steps onto contact rows, in the C-space metric.

    Args:
        rotation_radius: ``rho`` of the metric [m/rad].
        solver_iterations: Projected Gauss-Seidel sweeps of the fallback (:meth:`gauss_seidel`).
        compiled: Solve the pressed contacts' friction with the compiled code of
            :mod:`~rcerrt_ros.planning.compiled_friction` (the same results, faster); None for
            wherever numba is installed.

    Attributes:
        weight_inverse: ``(3,)`` the inverse metric ``W^-1``.
        solver_iterations, compiled: As the arguments (``compiled`` resolved).
    """

    def __init__(self, rotation_radius: float, solver_iterations: int = 12,
                 compiled: bool | None = None) -> None:
        self.weight_inverse = np.array([1.0, 1.0, 1.0 / rotation_radius ** 2])
        self.solver_iterations = solver_iterations
        if compiled and not NUMBA_INSTALLED:
            raise RcerrtError('the compiled friction solve needs numba, which is not installed')
        self.compiled = NUMBA_INSTALLED if compiled is None else compiled

    def factor_of(self, rows: 'ContactRows') -> '_Factor | None':
        """
        Return the :meth:`factorise` of packed rows.

        Computed once per packing (None for a single slot).
        """
        if rows.factor is None and rows.jac.shape[1] > 1:
            rows.factor = self.factorise(rows.jac, rows.active)
        return rows.factor

    def factorise(self, jac: np.ndarray, active: np.ndarray) -> '_Factor':
        """
        Return the parts of the active-set enumeration that depend on the rows only.

        See :class:`_Factor`.

        Every candidate set is padded to three slots with two dummy slots (an identity block, zero
        right-hand side and zero rows), so that all sets of every size are solved at once.
        """
        count, slots = active.shape
        # (M, 3)
        subsets = active_sets(slots)
        padded_scaled = np.zeros((count, slots + 2, 3))
        padded_scaled[:, :slots] = jac * self.weight_inverse
        gram = np.zeros((count, slots + 2, slots + 2))
        gram[:, :slots, :slots] = jac @ padded_scaled[:, :slots].transpose(0, 2, 1)
        gram[:, slots, slots] = gram[:, slots + 1, slots + 1] = 1.0
        padded_active = np.ones((count, slots + 2), dtype=bool)
        padded_active[:, :slots] = active
        adjugate, safe, regular = adjugates(gram.reshape(count, -1), set_entries(slots))
        return _Factor(slots, subsets, padded_scaled[:, subsets], adjugate, safe,
                       padded_active[:, subsets].all(axis=2) & regular)

    def solve(self, desired: np.ndarray, jac: np.ndarray, gaps: np.ndarray,
              active: np.ndarray, with_impulse: bool = False, split: int | None = None,
              fell_back: np.ndarray | None = None,
              factor: '_Factor | None' = None) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """
        Return the projection QP solved exactly by enumerating active sets.

        Vectorised over particles.

        The QP is strictly convex, so the step satisfying the KKT conditions is unique; with three
        degrees of freedom its multipliers can always be carried by at most three linearly
        independent constraints (Caratheodory). Every set of up to three slots is therefore tried
        at once: solve for its multipliers with the set held at zero gap, keep it when the
        multipliers are non-negative and every other row is satisfied. Particles whose every
        candidate is numerically degenerate fall back to :meth:`gauss_seidel`.

        Args and returns as :meth:`gauss_seidel`, and: ``split``: rows ``[0, split)`` and ``[split,
        P)`` are two independent batches (the fallback runs on each alone, as if they had been
        solved apart); ``fell_back``: ``(P,)`` booleans set where the fallback ran; ``factor``: the
        :meth:`factorise` of ``jac`` and ``active`` when already known (or of their first rows
        only, when they repeat the same rows: problem ``i`` then uses the factor's row ``i`` modulo
        its length). Where contacts are redundant (say two vertices of one edge on the floor), the
        impulses are carried by the first such set found, in slot order (deepest contact
        first).
        """
        tolerance = 1e-10
        slots = jac.shape[1]
        residual = np.einsum('pki,pi->pk', jac, desired) + gaps
        if slots == 1:
            return self._solve_one_row(desired, jac, active, residual, with_impulse)
        count = len(desired)
        step = desired.copy()
        impulse = np.zeros((count, slots + 2)) if with_impulse else None
        inactive = ~active
        solved = ((residual >= -tolerance) | inactive).all(axis=1)
        violated = (~solved).nonzero()[0]
        if violated.size:
            # Work on the particles whose command violates a row only (the others keep it).
            jac_v = jac[violated]
            if factor is None:
                factor = self.factorise(jac_v, active[violated])
            elif len(factor.safe) < count:
                factor = factor.take(violated % len(factor.safe))
            elif violated.size < count:
                factor = factor.take(violated)
            subsets = factor.subsets
            rhs = np.zeros((count, slots + 2))
            np.negative(residual, out=rhs[:, :slots])
            # Sets that are not usable (singular ones among them) are never chosen.
            multipliers = cramer(factor.adjugate, factor.safe,
                                 rhs[violated[:, None, None], subsets])  # (V, M, 3)
            candidate = (desired[violated][:, None, :]
                         + (multipliers[:, :, None, :] @ factor.scaled)[:, :, 0])
            # (V, M, K)
            rows = candidate @ jac_v.transpose(0, 2, 1) + gaps[violated][:, None, :]
            valid = (factor.usable
                     & (multipliers >= -tolerance).all(axis=2)
                     & ((rows >= -tolerance) | inactive[violated][:, None, :]).all(axis=2))
            found = valid.any(axis=1)
            if found.any():
                # The first valid set: the smallest, then the first in slot order.
                choice = valid[found].argmax(axis=1)
                which = found.nonzero()[0]
                particles = violated[which]
                step[particles] = candidate[which, choice]
                if with_impulse:
                    impulse[particles[:, None], subsets[choice]] = multipliers[which, choice]
                solved[particles] = True
        if with_impulse:
            impulse = impulse[:, :slots]
        if not solved.all():
            rest = (~solved).nonzero()[0]
            if fell_back is not None:
                fell_back[rest] = True
            self._fall_back(rest, split, desired, jac, gaps, active, step, impulse)
        return (step, impulse) if with_impulse else step

    def _solve_one_row(self, desired: np.ndarray, jac: np.ndarray, active: np.ndarray,
                       residual: np.ndarray,
                       with_impulse: bool) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Solve the projection with one constraint: push out along it when violated."""
        scaled = jac * self.weight_inverse
        multiplier = np.where(active[:, 0], np.maximum(-residual[:, 0], 0.0)
                              / np.maximum(np.sum(jac[:, 0] * scaled[:, 0], axis=1), 1e-12),
                              0.0)
        step = desired + multiplier[:, None] * scaled[:, 0]
        return (step, multiplier[:, None]) if with_impulse else step

    def _fall_back(self, rest: np.ndarray, split: int | None, desired: np.ndarray,
                   jac: np.ndarray, gaps: np.ndarray, active: np.ndarray, step: np.ndarray,
                   impulse: np.ndarray | None) -> None:
        """
        Solve the problems ``rest`` with :meth:`gauss_seidel`, into ``step`` (and ``impulse``).

        The two batches ``[0, split)`` and ``[split, P)`` are solved apart when ``split`` is
        given, as if they had been solved on their own.
        """
        for part in ((rest,) if split is None else (rest[rest < split], rest[rest >= split])):
            if part.size == 0:
                continue
            if impulse is not None:
                step[part], impulse[part] = self.gauss_seidel(desired[part], jac[part], gaps[part],
                                                              active[part], with_impulse=True)
            else:
                step[part] = self.gauss_seidel(desired[part], jac[part], gaps[part], active[part])

    def gauss_seidel(self, desired: np.ndarray, jac: np.ndarray, gaps: np.ndarray,
                     active: np.ndarray,
                     with_impulse: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """
        Projected Gauss-Seidel on the dual of the projection QP, vectorised over particles.

        Args:
            desired: ``(P, 3)`` commanded steps.
            jac: ``(P, K, 3)`` constraint rows; ``gaps`` ``(P, K)`` current gaps.
            active: ``(P, K)`` which slots hold a constraint.

        Returns:
            ``(P, 3)`` steps with ``jac . step + gap >= 0`` for every active row; with
            ``with_impulse`` also the ``(P, K)`` impulses (step corrections along each row).
        """
        scaled = jac * self.weight_inverse
        mass = np.where(active, np.sum(jac * scaled, axis=2), 1.0)
        inverse_mass = np.where(active, 1.0 / np.maximum(mass, 1e-12), 0.0)
        rows = [(jac[:, k, 0], jac[:, k, 1], jac[:, k, 2], gaps[:, k], inverse_mass[:, k],
                 scaled[:, k, 0], scaled[:, k, 1], scaled[:, k, 2]) for k in range(jac.shape[1])]
        impulse = np.zeros(gaps.shape)
        step_x, step_y, step_t = desired[:, 0].copy(), desired[:, 1].copy(), desired[:, 2].copy()
        iterations = 1 if jac.shape[1] == 1 else self.solver_iterations
        columns = [impulse[:, k] for k in range(jac.shape[1])]
        for _ in range(iterations):
            previous = impulse.copy()
            for column, (jx, jy, jt, gap, inv_mass, sx, sy, st) in zip(columns, rows):
                residual = jx * step_x + jy * step_y + jt * step_t + gap
                updated = np.maximum(column - residual * inv_mass, 0.0)
                change = updated - column
                step_x += sx * change
                step_y += sy * change
                step_t += st * change
                column[:] = updated
            if np.max(np.abs(impulse - previous)) < 1e-9:
                break
        step = np.stack([step_x, step_y, step_t], axis=1)
        return (step, impulse) if with_impulse else step

    def with_friction(self, desired: np.ndarray, rows: 'ContactRows', gaps: np.ndarray,
                      friction: np.ndarray, factor: '_Factor | None'
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Solve the projection with Coulomb friction at the contacts.

        The damper's quasi-static motion under friction: every row's normal impulse ``l_k >= 0``
        keeps its gap closed, and its tangential impulse ``f_k`` along :attr:`ContactRows.tangent`
        opposes the contact point's slip with ``|f_k| <= mu l_k`` (sticking below the bound). Only
        the particles that press on a contact in the frictionless solution are solved again: with
        one touching pair exactly (:func:`coulomb_one_contact`), with more by projected
        Gauss-Seidel over both kinds of rows started from the frictionless solution, and a
        frictionless projection of its result.

        Args:
            desired: ``(P, 3)`` commanded steps.
            rows: The packed contacts; ``gaps`` ``(P, K)`` their gaps.
            friction: ``(P,)`` Coulomb coefficients.
            factor: :meth:`factor_of` of ``rows``.

        Returns:
            ``(P, 3)`` steps, and the ``(P, K)`` normal and tangential impulses.
        """
        step, normal = self.solve(desired, rows.jac, gaps, rows.active, with_impulse=True,
                                  factor=factor)
        tangential = np.zeros_like(normal)
        pressed = ((normal > 0.0).any(axis=1) & (friction > 0.0)).nonzero()[0]
        if pressed.size == 0:
            return step, normal, tangential
        solve_pressed = (_compiled_press() if self.compiled else None) or _press
        rest, swept = solve_pressed(desired, step, normal, tangential, rows.jac, rows.tangent,
                                    gaps, rows.active, friction, pressed, self.weight_inverse,
                                    FRICTION_SWEEPS)
        if rest.size:
            # The sweeps may stop short of convergence: a last frictionless projection keeps
            # every contact from sinking in.
            step[rest], closing = self.solve(swept, rows.jac[rest], gaps[rest], rows.active[rest],
                                             with_impulse=True)
            normal[rest] += closing
        return step, normal, tangential


@functools.cache
def _compiled_press() -> Callable | None:
    """
    Return :func:`rcerrt_ros.planning.compiled_friction.press`, or None where it cannot be loaded.

    Resolved once per process, on first use: numba's import takes about 0.3 s, which processes
    that never solve friction (the simulator) do not pay. Where numba cannot load or set up its
    cache (say the module's file is replaced while it starts), the process goes on with the
    numpy solve, which gives the same results, and says so once.
    """
    try:
        from rcerrt_ros.planning.compiled_friction import press
    except (ImportError, RuntimeError, OSError) as error:
        _LOG.warning('the compiled friction solve cannot be loaded (%s: %s); solving in numpy',
                     type(error).__name__, error)
        return None
    return press


def load_compiled_solve() -> bool:
    """
    Load the compiled friction solve now (compiling it where numba's cache lacks it).

    Nodes call it at start-up, so that numba's import and a compile do not land in time-critical
    work: an executor building a replanning belief in the model holds the interpreter, and so
    its sensor callbacks, for as long as that takes.

    Returns:
        Whether the compiled solve is in use (False without numba, or where it cannot load).
    """
    if not NUMBA_INSTALLED or _compiled_press() is None:
        return False
    from rcerrt_ros.planning.compiled_friction import warm_up
    warm_up()
    return True


def _press(desired: np.ndarray, step: np.ndarray, normal: np.ndarray, tangential: np.ndarray,
           jac: np.ndarray, tangent: np.ndarray, gaps: np.ndarray, active: np.ndarray,
           friction: np.ndarray, pressed: np.ndarray, weight_inverse: np.ndarray,
           sweeps: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Solve the pressed particles with friction in numpy: the reference of the compiled solve.

    Arguments, returns and the in-place updates as
    :func:`rcerrt_ros.planning.compiled_friction.press`.
    """
    jac, tangent = jac[pressed], tangent[pressed]
    gap, active = gaps[pressed], active[pressed]
    lam, rub = normal[pressed], tangential[pressed]
    sub_step = step[pressed]
    # One touching pair: its two rows solved exactly (most pressed particles have one).
    single = (active.sum(axis=1) == 1).nonzero()[0]
    slot = np.argmax(active[single], axis=1)
    one_step, one_normal, one_rub, exact = coulomb_one_contact(
        desired[pressed[single]], jac[single, slot], tangent[single, slot], gap[single, slot],
        friction[pressed[single]], weight_inverse)
    done, slot = single[exact], slot[exact]
    sub_step[done], lam[done, slot], rub[done, slot] = (one_step[exact], one_normal[exact],
                                                        one_rub[exact])
    solved = np.zeros(pressed.size, dtype=bool)
    solved[done] = True
    rest = (~solved).nonzero()[0]
    swept = np.empty((0, 3))
    if rest.size:
        lam_rest, rub_rest = lam[rest], rub[rest]
        swept = friction_sweeps(sub_step[rest], jac[rest], tangent[rest], gap[rest],
                                active[rest], friction[pressed[rest]], lam_rest, rub_rest,
                                weight_inverse, sweeps)
        lam[rest], rub[rest] = lam_rest, rub_rest
    step[pressed], normal[pressed], tangential[pressed] = sub_step, lam, rub
    return pressed[rest], swept


def coulomb_one_contact(desired: np.ndarray, jac: np.ndarray, tangent: np.ndarray,
                        gap: np.ndarray, mu: np.ndarray,
                        weight_inverse: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Solve one pressed contact with Coulomb friction exactly, for every particle at once.

    With one touching pair the projection has two rows: the normal impulse ``l >= 0`` closes the
    gap and the tangential one ``f`` stops the slip (sticking) or bounds it, ``f = -mu l`` times
    the slip's sign (sliding); a contact the command opens carries none. Each case is a 2x2 or
    1x1 linear system; the one whose conditions hold is the solution. Where none does (a lever
    so long that pressing raises the friction faster than the normal impulse), the caller falls
    back to :func:`friction_sweeps`.

    Args:
        desired: ``(P, 3)`` commanded steps.
        jac, tangent: ``(P, 3)`` the normal and tangential rows; ``gap`` ``(P,)``.
        mu: ``(P,)`` friction coefficients.
        weight_inverse: ``(3,)`` the inverse metric.

    Returns:
        ``(P, 3)`` steps, ``(P,)`` normal and tangential impulses, and ``(P,)`` whether solved.
    """
    scaled_n, scaled_t = jac * weight_inverse, tangent * weight_inverse
    a = _dot3(jac, scaled_n)
    b = _dot3(tangent, scaled_n)
    c = _dot3(tangent, scaled_t)
    closing = _dot3(jac, desired) + gap
    slip = _dot3(tangent, desired)
    determinant = np.maximum(a * c - b * b, 1e-300)
    lam = (b * slip - c * closing) / determinant
    rub = (b * closing - a * slip) / determinant
    solved = (lam >= 0.0) & (np.abs(rub) <= mu * lam)
    # A contact the command leaves carries no impulse.
    free = closing >= 0.0
    lam, rub = np.where(free, 0.0, lam), np.where(free, 0.0, rub)
    solved |= free
    for sign in (1.0, -1.0):
        if solved.all():
            break
        pivot = a + sign * mu * b
        sliding = -closing / np.where(pivot > 1e-12, pivot, 1.0)
        moving = slip + (b + sign * mu * c) * sliding
        fits = ~solved & (pivot > 1e-12) & (sliding >= 0.0) & (sign * moving <= 0.0)
        lam = np.where(fits, sliding, lam)
        rub = np.where(fits, sign * mu * sliding, rub)
        solved |= fits
    result = desired + scaled_n * lam[:, None] + scaled_t * rub[:, None]
    return result, lam, rub, solved


def _dot3(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Row-wise dot products of two ``(P, 3)`` arrays."""
    return left[:, 0] * right[:, 0] + left[:, 1] * right[:, 1] + left[:, 2] * right[:, 2]


def friction_sweeps(step: np.ndarray, jac: np.ndarray, tangent: np.ndarray, gap: np.ndarray,
                    active: np.ndarray, mu: np.ndarray, normal: np.ndarray,
                    tangential: np.ndarray, weight_inverse: np.ndarray,
                    sweeps: int | None = None) -> np.ndarray:
    """
    Projected Gauss-Seidel over the normal and tangential rows of every contact slot.

    See :meth:`Projection.with_friction`; written per component, as
    :meth:`Projection.gauss_seidel`.

    Args:
        step: ``(P, 3)`` the starting steps.
        jac, tangent: ``(P, K, 3)`` normal and tangential rows; ``gap`` and ``active`` ``(P, K)``.
        mu: ``(P,)`` friction coefficients.
        normal, tangential: ``(P, K)`` starting impulses, updated in place.
        weight_inverse: ``(3,)`` the inverse metric.
        sweeps: Most sweeps (None: :data:`FRICTION_SWEEPS`).

    Returns:
        ``(P, 3)`` the steps.
    """
    scaled_n, scaled_t = jac * weight_inverse, tangent * weight_inverse
    inverse_n = np.where(active, 1.0 / np.maximum(np.sum(jac * scaled_n, axis=2), 1e-12), 0.0)
    inverse_t = np.where(active, 1.0 / np.maximum(np.sum(tangent * scaled_t, axis=2), 1e-12), 0.0)
    slots = [(jac[:, k, 0], jac[:, k, 1], jac[:, k, 2], gap[:, k], inverse_n[:, k],
              scaled_n[:, k, 0], scaled_n[:, k, 1], scaled_n[:, k, 2],
              tangent[:, k, 0], tangent[:, k, 1], tangent[:, k, 2], inverse_t[:, k],
              scaled_t[:, k, 0], scaled_t[:, k, 1], scaled_t[:, k, 2], normal[:, k],
              tangential[:, k]) for k in range(jac.shape[1]) if active[:, k].any()]
    x, y, t = step[:, 0].copy(), step[:, 1].copy(), step[:, 2].copy()
    for _ in range(FRICTION_SWEEPS if sweeps is None else sweeps):
        before = x.copy(), y.copy(), t.copy()
        for (nx, ny, nt, g, inv_n, snx, sny, snt, tx, ty, tt, inv_t, stx, sty, stt, lam,
             rub) in slots:
            updated = np.maximum(lam - (nx * x + ny * y + nt * t + g) * inv_n, 0.0)
            change = updated - lam
            x += snx * change
            y += sny * change
            t += snt * change
            lam[:] = updated
            bound = mu * updated
            updated = np.minimum(np.maximum(rub - (tx * x + ty * y + tt * t) * inv_t, -bound),
                                 bound)
            change = updated - rub
            x += stx * change
            y += sty * change
            t += stt * change
            rub[:] = updated
        if max(np.max(np.abs(x - before[0])), np.max(np.abs(y - before[1])),
               np.max(np.abs(t - before[2]))) < 1e-7:
            break
    return np.stack([x, y, t], axis=1)
