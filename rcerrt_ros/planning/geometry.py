"""
Planar geometry: convex polygons with named edges and SE(2) helpers, vectorised with numpy.

Conventions: a configuration is ``(x, y, theta)`` in metres and radians; a polygon's vertices are
counter-clockwise; edge ``i`` runs from vertex ``i`` to vertex ``i + 1``; its outward normal points
to the right of that direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rcerrt_ros.exceptions import GeometryError

#: Names given to the four edges of an axis-aligned box, in counter-clockwise order from the
#: bottom.
BOX_EDGE_NAMES = ('bottom', 'right', 'top', 'left')


def rotation_matrices(theta: np.ndarray) -> np.ndarray:
    """
    Rotation matrices for an array of angles.

    Args:
        theta: Angles [rad], any shape ``S``.

    Returns:
        Array of shape ``S + (2, 2)``.
    """
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def transform_points(configs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """
    Place points given in the gripper frame into the world for many configurations.

    Args:
        configs: ``(P, 3)`` configurations.
        points: ``(V, 2)`` points in the gripper frame.

    Returns:
        ``(P, V, 2)`` world coordinates.
    """
    c = np.cos(configs[:, 2])[:, None]
    s = np.sin(configs[:, 2])[:, None]
    x = configs[:, 0:1] + c * points[None, :, 0] - s * points[None, :, 1]
    y = configs[:, 1:2] + s * points[None, :, 0] + c * points[None, :, 1]
    return np.stack([x, y], axis=-1)


def inverse_transform_points(configs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """
    Express world points in the gripper frame of many configurations.

    Args:
        configs: ``(P, 3)`` configurations.
        points: ``(V, 2)`` world points.

    Returns:
        ``(P, V, 2)`` coordinates in each gripper frame.
    """
    c = np.cos(configs[:, 2])[:, None]
    s = np.sin(configs[:, 2])[:, None]
    dx = points[None, :, 0] - configs[:, 0:1]
    dy = points[None, :, 1] - configs[:, 1:2]
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def rotate_vectors(theta: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate vectors ``(..., 2)`` by angles broadcast against their leading shape."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * vectors[..., 0] - s * vectors[..., 1],
                     s * vectors[..., 0] + c * vectors[..., 1]], axis=-1)


def wrap_angle(theta: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to ``[-pi, pi)``."""
    return (np.asarray(theta) + np.pi) % (2.0 * np.pi) - np.pi


def _segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """Tell whether the open segments p1-p2 and q1-q2 properly intersect."""
    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return d1 * d2 < 0.0 and d3 * d4 < 0.0


@dataclass(frozen=True)
class Polygon:
    """
    A convex polygon with one name per edge.

    Attributes:
        name: Name of the body or gripper part, e.g. ``object`` or ``left_finger``.
        vertices: ``(V, 2)`` vertices, counter-clockwise.
        edge_names: One name per edge (edge ``i`` joins vertex ``i`` and ``i + 1``).
    """

    name: str
    vertices: np.ndarray
    edge_names: tuple[str, ...]
    _normals: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        vertices = np.asarray(self.vertices, dtype=float)
        object.__setattr__(self, 'vertices', vertices)
        validate_convex_polygon(vertices, self.name)
        if len(self.edge_names) != len(vertices):
            raise GeometryError(
                f'{self.name}: {len(vertices)} edges but {len(self.edge_names)} edge names')
        tangents = np.roll(vertices, -1, axis=0) - vertices
        lengths = np.linalg.norm(tangents, axis=1)
        normals = np.stack([tangents[:, 1], -tangents[:, 0]], axis=1) / lengths[:, None]
        object.__setattr__(self, '_normals', normals)

    @classmethod
    def box(cls, name: str, center: tuple[float, float], size: tuple[float, float],
            angle: float = 0.0, edge_names: tuple[str, ...] = BOX_EDGE_NAMES) -> 'Polygon':
        """
        Return an (optionally rotated) rectangle.

        Edges named bottom, right, top, left by default.
        """
        hx, hy = size[0] / 2.0, size[1] / 2.0
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = np.cos(angle), np.sin(angle)
        rotated = corners @ np.array([[c, s], [-s, c]])
        return cls(name, rotated + np.asarray(center, dtype=float), tuple(edge_names))

    @property
    def edge_starts(self) -> np.ndarray:
        """``(V, 2)`` first vertex of each edge."""
        return self.vertices

    @property
    def edge_vectors(self) -> np.ndarray:
        """``(V, 2)`` vector from the first to the second vertex of each edge."""
        return np.roll(self.vertices, -1, axis=0) - self.vertices

    @property
    def normals(self) -> np.ndarray:
        """``(V, 2)`` unit outward normals."""
        return self._normals

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points ``(..., 2)`` lie inside the polygon shrunk by ``margin``."""
        rel = points[..., None, :] - self.vertices
        signed = np.einsum('...ek,ek->...e', rel, self.normals)
        return np.all(signed < -margin, axis=-1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(min, max)``."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)


def validate_convex_polygon(vertices: np.ndarray, name: str) -> None:
    """
    Check that a vertex list forms a closed, simple, counter-clockwise convex polygon.

    Raises:
        GeometryError: naming the polygon and what is wrong.
    """
    if vertices.ndim != 2 or vertices.shape[1] != 2:
        raise GeometryError(f'{name}: vertices must be a list of [x, y] pairs')
    count = len(vertices)
    if count < 3:
        raise GeometryError(
            f'{name}: a polygon needs at least 3 vertices, got {count} (open polygon)')
    if not np.all(np.isfinite(vertices)):
        raise GeometryError(f'{name}: vertices must be finite numbers')
    edges = np.roll(vertices, -1, axis=0) - vertices
    if np.any(np.linalg.norm(edges, axis=1) < 1e-9):
        raise GeometryError(f'{name}: repeated vertex (zero-length edge); do not close the '
                            'polygon by repeating the first vertex')
    for i in range(count):
        for j in range(i + 2, count):
            if i == 0 and j == count - 1:
                continue
            if _segments_cross(vertices[i], vertices[(i + 1) % count], vertices[j],
                               vertices[(j + 1) % count]):
                raise GeometryError(f'{name}: self-intersecting polygon (edges {i} and {j} cross)')
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1,
                                                                                   axis=0)[:, 0]
    if np.all(cross <= 1e-12):
        raise GeometryError(
            f'{name}: vertices are clockwise or degenerate; list them counter-clockwise')
    if np.any(cross < -1e-12):
        raise GeometryError(f'{name}: polygon is not convex; split it into convex parts')
