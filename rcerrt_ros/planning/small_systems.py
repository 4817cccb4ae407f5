"""
Batches of small linear systems, as the forward model's projection solves them (ROS-free).

The projection of a command onto up to three active contact constraints tries every set of one,
two or three of a particle's candidate contacts at once: :func:`active_sets` numbers the sets,
:func:`principal_entries` and :func:`set_entries` say which entries of the Gram matrix each set's
3x3 system reads, :func:`adjugates` gives the adjugates and determinants of all of them in one
gather, and :func:`cramer` solves them. The layouts are part of the results' bits: the products
are written into C-ordered arrays because the sums that follow depend on it.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np


@functools.lru_cache(maxsize=None)
def active_sets(slots: int) -> np.ndarray:
    """
    Index array ``(M, 3)`` of every set of 1, 2 or 3 slots out of ``slots``, smallest sets first.

    Each padded to three with the dummy slots ``slots`` and ``slots + 1``.
    """
    sets = [list(subset) + [slots, slots + 1][:3 - size]
            for size in range(1, min(3, slots) + 1)
            for subset in itertools.combinations(range(slots), size)]
    return np.array(sets, dtype=int)


def principal_entries(size: int, subsets: np.ndarray) -> np.ndarray:
    """
    Return flat indices into a ``(size, size)`` matrix of what :func:`adjugates` reads.

    It reads the 3x3 principal submatrices ``matrix[s][:, s]`` of the sets ``s`` of ``subsets``
    ``(M, 3)``.

    Entry ``(k, j)`` of a submatrix's adjugate is the cofactor ``a_{j+1,k+1} a_{j+2,k+2} -
    a_{j+1,k+2} a_{j+2,k+1}`` (indices mod 3). The result concatenates the four factors of every
    adjugate entry (``4 x M x 3 x 3``, in the adjugate's layout), the first rows ``(M, 3)`` and the
    diagonals ``(3, M)``.
    """
    j = np.arange(3)[None, :]
    k = np.arange(3)[:, None]

    def entry(row: np.ndarray, column: np.ndarray) -> np.ndarray:
        return subsets[:, row % 3] * size + subsets[:, column % 3]                      # (M, 3, 3)

    factors = [entry(j + 1, k + 1), entry(j + 2, k + 2), entry(j + 1, k + 2), entry(j + 2, k + 1)]
    first_row = subsets[:, :1] * size + subsets                                          # (M, 3)
    diagonal = (subsets * (size + 1)).T                                                  # (3, M)
    return np.concatenate([f.ravel() for f in factors] + [first_row.ravel(), diagonal.ravel()])


@functools.lru_cache(maxsize=None)
def set_positions(slots: int, fewer: int) -> np.ndarray:
    """
    Positions in :func:`active_sets` of ``slots`` of the candidate sets of ``fewer`` slots.

    Those of the slots below ``fewer``, with the dummy slots ``fewer`` and ``fewer + 1``
    renumbered.
    """
    position = {tuple(subset): i for i, subset in enumerate(active_sets(slots).tolist())}
    return np.array([position[tuple(v if v < fewer else v - fewer + slots for v in subset)]
                     for subset in active_sets(fewer).tolist()])


@functools.lru_cache(maxsize=None)
def set_entries(slots: int) -> np.ndarray:
    """
    Return :func:`principal_entries` of the padded Gram matrix for the candidate sets.

    The candidate sets are :func:`active_sets`.
    """
    return principal_entries(slots + 2, active_sets(slots))


def adjugates(matrix: np.ndarray,
              entries: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Adjugates and determinants of batches of 3x3 principal submatrices, for Cramer's rule.

    Args:
        matrix: ``(..., N * N)`` flattened square matrices.
        entries: Their :func:`principal_entries` for ``M`` sets.

    Returns:
        The adjugates ``(..., M, 3, 3)`` (contiguous), the determinants with 1 where singular, and
        a mask of the regular submatrices (determinant above ``1e-9`` times the diagonal's
        product).
    """
    # Per set: four factors of each of the nine adjugate entries, the first row (3) and the
    # diagonal (3).
    sets = len(entries) // (4 * 9 + 3 + 3)
    gathered = matrix[..., entries]
    lead = gathered.shape[:-1]
    factors = 9 * sets
    first, second, third, fourth = (gathered[..., i * factors:(i + 1) * factors] for i in range(4))
    # Products written into C-ordered arrays: the matrix products and sums that follow depend on
    # the layout.
    adjugate = np.multiply(first, second, out=np.empty(lead + (factors,)))
    adjugate = np.subtract(adjugate, third * fourth, out=adjugate).reshape(lead + (sets, 3, 3))
    first_row = gathered[..., 4 * factors:4 * factors + 3 * sets].reshape(lead + (sets, 3))
    diagonal = gathered[..., 4 * factors + 3 * sets:].reshape(lead + (3, sets))
    det = np.multiply(first_row, adjugate[..., :, 0], out=np.empty(lead + (sets, 3))).sum(axis=-1)
    regular = np.abs(det) > 1e-9 * np.maximum(diagonal[..., 0, :] * diagonal[..., 1, :]
                                              * diagonal[..., 2, :], 1e-300)
    return adjugate, np.where(regular, det, 1.0), regular


def cramer(adjugate: np.ndarray, safe: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """
    Solutions ``(..., 3)`` of 3x3 systems from their :func:`adjugates`.

    Finite but meaningless where singular: callers mask those with the regular mask.
    """
    return (adjugate @ rhs[..., None])[..., 0] / safe[..., None]
