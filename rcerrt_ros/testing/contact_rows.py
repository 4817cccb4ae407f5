"""
Random contact rows for the projection's tests and benchmarks (ROS-free).

Contacts at random normals and at levers up to 0.2 m about the gripper origin, as the grasp
scenario's pads and fingers make them, with some slots empty and gaps within 2 mm either way.
"""

from __future__ import annotations

import numpy as np
from rcerrt_ros.planning.projection import ContactRows


def random_contact_rows(rng: np.random.Generator, count: int, slots: int) -> ContactRows:
    """
    Return ``count`` particles' rows of ``slots`` slots each.

    A slot holds a contact with probability 0.6, the first slot with 0.92, so that most particles
    touch and some touch once only.
    """
    angle = rng.uniform(0.0, 2.0 * np.pi, (count, slots))
    nx, ny = np.cos(angle), np.sin(angle)
    lx, ly = rng.uniform(-0.2, 0.2, (2, count, slots))
    jac = np.stack([nx, ny, lx * ny - ly * nx], axis=2)
    tangent = np.stack([-ny, nx, lx * nx + ly * ny], axis=2)
    active = rng.random((count, slots)) < 0.6
    active[:, 0] |= rng.random(count) < 0.8
    gaps = np.where(active, rng.uniform(-0.002, 0.002, (count, slots)), 0.0)
    unused = np.zeros(0, dtype=int)
    return ContactRows(jac, gaps, active, unused, unused, unused, unused, unused, unused, tangent)
