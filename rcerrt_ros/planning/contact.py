"""
Contact geometry between the gripper and the world, vectorised over particles.

Contacts are vertex-edge pairs of convex polygons, of two kinds:

* ``A``: a gripper vertex against a world edge;
* ``B``: a world vertex against a gripper edge.

A pair *touches* when the vertex lies within ``tolerance`` of the edge's line and within its
extent. Each touching pair names a contact: the robot surface (a silent part such as
``left_finger``, or a sensing side such as ``left_fingertip.tip``), the world surface (``floor``,
``object.top``) and the contact normal, pointing from the world into the robot. The side of a
sensor surface in the contact state is decided from the normal in the gripper frame
(:func:`classify_side`); what the executor senses (the observable signature) is read from the pad's
predicted wrench with the rule it applies to measured wrenches
(:mod:`rcerrt_ros.planning.observation`).

The contact state of a particle is stored as a boolean matrix over (robot surface, world surface);
the observable signature is the set of sensing sides in it.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from rcerrt_ros.planning.geometry import rotate_vectors
from rcerrt_ros.planning.scenario import Scenario, Sensor

#: Edges of the gripper and the world within this angle [rad] of each other touch all along where
#: they lie on each other (two contact points); at a larger angle, where two corners meet, only
#: along one of them at a time (see :meth:`ContactModel.touching_pairs`).
FLAT_ANGLE = 0.05

#: Distance [m] from an edge's end within which a vertex on the edge's line may be at the other
#: polygon's corner, where the line need not bound the polygon (see
#: :meth:`ContactModel.touching_pairs`).
CORNER_REACH = 0.02

#: Columns of the products ``c x, s y, s x, c y`` in :meth:`ContactModel.pair_values`'s design
#: matrix.
_TRIG_COLUMNS = np.array([2, 3, 3, 2])
_POSITION_COLUMNS = np.array([0, 1, 0, 1])


def classify_side(sensor: Sensor, normal_gripper: np.ndarray) -> np.ndarray:
    """
    Which sensing side a contact normal belongs to.

    Args:
        sensor: The pad.
        normal_gripper: ``(..., 2)`` unit contact normals (world into robot) in the gripper frame;
            this is also the direction of the force the world applies to the pad.

    Returns:
        Integer indices into ``list(sensor.sides)`` of shape ``(...)``: the side whose inward
        normal is closest to the given normal.
    """
    inward = -np.stack(list(sensor.sides.values()))
    return np.argmax(normal_gripper @ inward.T, axis=-1)


@dataclass(frozen=True)
class ContactSummary:
    """
    Per-particle contact information at one configuration.

    Attributes:
        bits: ``(P, NR, NW)`` booleans, the contact state.
        normals: ``(P, NR, 2)`` summed gripper-frame normals per robot surface (normalise to use).
        penetration: ``(P,)`` deepest penetration [m] (0 when none).
    """

    bits: np.ndarray
    normals: np.ndarray
    penetration: np.ndarray


class ContactModel:
    """
    Precomputed polygon arrays of one scenario, with vectorised contact queries.

    Args:
        scenario: The scenario whose world and gripper are modelled.
        tolerance: Distance [m] under which a vertex touches an edge.
        depth_limit: Depth [m] beneath an edge to which a vertex is still taken as touching it.
    """

    def __init__(self, scenario: Scenario, tolerance: float = 1e-3,
                 depth_limit: float = 0.01) -> None:
        self.scenario = scenario
        self.tolerance = tolerance
        self.depth_limit = depth_limit
        self._init_surfaces()
        self._init_robot_geometry()
        self._init_world_geometry()
        self._init_pairs()

    def _init_surfaces(self) -> None:
        """Give the robot surfaces (parts, then each sensor's sides) and the world's indices."""
        scenario = self.scenario
        gripper = scenario.gripper
        robot_surfaces: list[str] = [part.name for part in gripper.parts]
        self.sensor_surface_ids: list[np.ndarray] = []
        for sensor in gripper.sensors:
            ids = []
            for side in sensor.sides:
                ids.append(len(robot_surfaces))
                robot_surfaces.append(f'{sensor.name}.{side}')
            self.sensor_surface_ids.append(np.array(ids))
        self.robot_surfaces = tuple(robot_surfaces)
        self.bits_shape = (len(self.robot_surfaces), len(scenario.world.surfaces))
        self.is_sensor_surface = np.array([i >= len(gripper.parts)
                                           for i in range(len(robot_surfaces))])
        self.world_surfaces = scenario.world.surfaces

    def _init_robot_geometry(self) -> None:
        """Flatten the gripper's vertices and edges (parts, then sensors) into arrays."""
        gripper = self.scenario.gripper
        shapes = gripper.shapes
        n_parts = len(gripper.parts)
        # Robot vertices and edges, flattened; shape index -1..: parts then sensors.
        self.robot_vertices = np.concatenate([s.vertices for s in shapes])
        self.robot_vertex_shape = np.concatenate([np.full(len(s.vertices), i) for i,
                                                  s in enumerate(shapes)])
        self.robot_edge_start = np.concatenate([s.edge_starts for s in shapes])
        vectors = np.concatenate([s.edge_vectors for s in shapes])
        self.robot_edge_length = np.linalg.norm(vectors, axis=1)
        self.robot_edge_tangent = vectors / self.robot_edge_length[:, None]
        self.robot_edge_normal = np.concatenate([s.normals for s in shapes])
        self.robot_edge_shape = np.concatenate([np.full(len(s.vertices), i) for i,
                                                s in enumerate(shapes)])
        self.robot_shape_ranges = _ranges([len(s.vertices) for s in shapes])
        # Robot surface of a contact on a silent shape; sensors are decided by the normal.
        self.shape_surface = np.array([i if i < n_parts else -1 for i in range(len(shapes))])
        self.shape_sensor = np.array([i - n_parts if i >= n_parts else -1
                                      for i in range(len(shapes))])
        self._sensor_inward = [-np.stack(list(s.sides.values())) for s in gripper.sensors]
        #: ``(S, 2)`` sensor frame origins (pad centroids) in the gripper frame.
        self.sensor_origins = np.array([sensor.origin for sensor in gripper.sensors])

    def _init_world_geometry(self) -> None:
        """Flatten the world bodies' vertices and edges, and the edge offsets of both kinds."""
        bodies = self.scenario.world.bodies
        self.world_vertices = np.concatenate([b.vertices for b in bodies])
        self.world_edge_start = np.concatenate([b.edge_starts for b in bodies])
        vectors = np.concatenate([b.edge_vectors for b in bodies])
        self.world_edge_length = np.linalg.norm(vectors, axis=1)
        self.world_edge_tangent = vectors / self.world_edge_length[:, None]
        self.world_edge_normal = np.concatenate([b.normals for b in bodies])
        surface_index = {name: i for i, name in enumerate(self.world_surfaces)}
        self.world_edge_surface = np.array([surface_index[n] for b in bodies
                                            for n in b.edge_names])
        self.world_body_ranges = _ranges([len(b.vertices) for b in bodies])
        # The body of each world surface (a surface name shared by bodies maps to the first one).
        self.world_surface_body = np.array([next(i for i,
                                                 b in enumerate(bodies) if name in b.edge_names)
                                            for name in self.world_surfaces])
        self._surface_body_onehot = np.eye(len(bodies), dtype=int)[self.world_surface_body]
        # For a world vertex, its two adjacent edges (the one ending and the one starting there).
        adjacent = []
        for start, count in self.world_body_ranges:
            for k in range(count):
                adjacent.append((start + (k - 1) % count, start + k))
        self.world_vertex_edges = np.array(adjacent)
        self._world_starts = np.array([start for start, _ in self.world_body_ranges])
        self._robot_starts = np.array([start for start, _ in self.robot_shape_ranges])
        self._world_stride = _common_count(self.world_body_ranges)
        self._robot_stride = _common_count(self.robot_shape_ranges)
        # When world bodies and gripper shapes all have as many edges, and as many edges in all,
        # the distances of both kinds form one (P, Vr + Vw, E) array of the same polygon layout.
        self._one_layout = (self._world_stride is not None
                            and self._world_stride == self._robot_stride
                            and len(self.world_edge_start) == len(self.robot_edge_start))
        #: ``(Ew,)`` and ``(Er,)`` each world and gripper edge's offset along its normal and
        #: tangent (its start dotted with them), so that distances are one matrix product; the
        #: forward model's exact gaps use them too.
        self.world_offset_normal = np.sum(self.world_edge_start * self.world_edge_normal, axis=1)
        self.world_offset_tangent = np.sum(self.world_edge_start * self.world_edge_tangent,
                                           axis=1)
        self.robot_offset_normal = np.sum(self.robot_edge_start * self.robot_edge_normal, axis=1)
        self.robot_offset_tangent = np.sum(self.robot_edge_start * self.robot_edge_tangent,
                                           axis=1)

    def _init_pairs(self) -> None:
        """Give every vertex-edge pair of both kinds an index, and tabulate what each one needs."""
        #: Pairs of both kinds, in one flat numbering: pair ``j < Vr * Ew`` is gripper vertex
        #: ``j // Ew`` against world edge ``j % Ew``, the others world vertex ``(j - Vr * Ew) //
        #: Er`` against gripper edge ``(j - Vr * Ew) % Er`` (see :meth:`pair_values`).
        self.pair_count_a = len(self.robot_vertices) * len(self.world_edge_start)
        self.pair_count = self.pair_count_a + len(self.world_vertices) * len(self.robot_edge_start)
        #: ``(pair_count,)`` the length of each pair's edge.
        self.pair_edge_length = np.concatenate([np.tile(self.world_edge_length,
                                                        len(self.robot_vertices)),
                                                np.tile(self.robot_edge_length,
                                                        len(self.world_vertices))])
        #: ``(pair_count,)`` the vertex and the edge of each pair, numbered within its kind, and
        #: the gripper shape it involves (the vertex's for gripper vertices, the edge's for world
        #: vertices).
        vertex_a, edge_a = np.divmod(np.arange(self.pair_count_a), len(self.world_edge_start))
        vertex_b, edge_b = np.divmod(np.arange(self.pair_count - self.pair_count_a),
                                     len(self.robot_edge_start))
        self.pair_vertex = np.concatenate([vertex_a, vertex_b])
        self.pair_edge = np.concatenate([edge_a, edge_b])
        self.pair_shape = np.concatenate([self.robot_vertex_shape[vertex_a],
                                          self.robot_edge_shape[edge_b]])
        #: ``(pair_count,)`` whether the pair's gripper shape is a part, which senses nothing.
        self.pair_silent = self.shape_surface[self.pair_shape] >= 0
        #: ``(Er,)`` and ``(Ew,)`` the vertex each gripper and world edge ends at (edge ``i``
        #: starts at vertex ``i``).
        self.robot_edge_end = np.array([start + (k + 1) % count for start,
                                        count in self.robot_shape_ranges
                                        for k in range(count)])
        self.world_edge_end = np.array([start + (k + 1) % count for start,
                                        count in self.world_body_ranges
                                        for k in range(count)])
        self._pair_polygon, self._pair_neighbours, neighbour_lengths = self._pair_feature_tables(
            vertex_a, edge_a, vertex_b, edge_b)
        # How far beneath an edge's line a neighbour of a touching vertex may reach with the line
        # still separating: the tolerance, and an edge of the neighbour's length tilted by
        # ``FLAT_ANGLE`` (edges lying on each other within that angle touch all along).
        self._neighbour_slack = self.tolerance + math.sin(FLAT_ANGLE) * neighbour_lengths
        self._pair_basis = self._pair_distance_basis()

    # ------------------------------------------------------------------ pair geometry
    def _pair_feature_tables(self, vertex_a: np.ndarray, edge_a: np.ndarray, vertex_b: np.ndarray,
                             edge_b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return, for every flat pair, the pairs that decide whether it is a contact.

        See :meth:`touching_pairs`.

        Returns:
            ``(N, M)`` the pairs of its vertex with every edge of its edge's polygon (``M`` = the
            most edges of a polygon; shorter polygons repeat their last edge), ``(N, 2)`` the pairs
            of the two vertices next to its vertex (on the vertex's own polygon) with its edge, and
            ``(N, 2)`` the lengths of the edges from its vertex to them.
        """
        def polygon_edges(ranges: list[tuple[int, int]], most: int) -> np.ndarray:
            return np.array([[start + min(k, count - 1) for k in range(most)]
                             for start, count in ranges for _ in range(count)])

        most = max(count for _, count in self.robot_shape_ranges + self.world_body_ranges)
        world_edges, robot_edges = len(self.world_edge_start), len(self.robot_edge_start)
        # Kind A: gripper vertex v against world edge e is pair v * Ew + e; kind B: world vertex w
        # against gripper edge r is pair_count_a + w * Er + r.
        polygon_a = vertex_a[:, None] * world_edges + polygon_edges(self.world_body_ranges,
                                                                    most)[edge_a]
        polygon_b = (self.pair_count_a + vertex_b[:, None] * robot_edges
                     + polygon_edges(self.robot_shape_ranges, most)[edge_b])
        # A vertex's previous neighbour starts the edge ending at it, its next one ends the edge
        # starting there (edge i starts at vertex i): the edge-end table and its inverse.
        robot_near = np.stack([np.argsort(self.robot_edge_end), self.robot_edge_end], axis=1)
        world_near = np.stack([self.world_vertex_edges[:, 0], self.world_edge_end], axis=1)
        near_a = robot_near[vertex_a] * world_edges + edge_a[:, None]
        near_b = self.pair_count_a + world_near[vertex_b] * robot_edges + edge_b[:, None]
        # The edge before a vertex ends at it, the one after starts there (edge i starts at vertex
        # i).
        lengths_a = self.robot_edge_length[np.stack([robot_near[vertex_a, 0], vertex_a], axis=1)]
        lengths_b = self.world_edge_length[np.stack([world_near[vertex_b, 0], vertex_b], axis=1)]
        return (np.concatenate([polygon_a, polygon_b]), np.concatenate([near_a, near_b]),
                np.concatenate([lengths_a, lengths_b]))

    def _pair_distance_basis(self) -> np.ndarray:
        """
        Return every pair quantity as a linear form in the configuration terms.

        The terms are ``(x, y, c, s, c x, s y, s x, c y, 1)``.

        A gripper vertex ``r`` is at ``t + R r`` in the world, so its distance along a world edge
        direction ``n`` (offset ``o``) is ``x n_x + y n_y + c (r . n) + s (r x n) - o``. A world
        vertex ``w`` is at ``R^T (w - t)`` in the gripper frame: its distance along a gripper
        edge direction ``m`` is ``c (w . m) + s (w x m) - c x m_x - s y m_x + s x m_y - c y m_y -
        o``.
        :meth:`pair_values` is then one ``(P, 9) @ (2, 9, N)`` product: the distances of both kinds
        (along the edge normals), and their along-edge coordinates (along the tangents).
        """
        r = self.robot_vertices[:, None, :]
        gripper_vertex = []
        for direction, off in ((self.world_edge_normal, self.world_offset_normal),
                               (self.world_edge_tangent, self.world_offset_tangent)):
            d = np.broadcast_to(direction[None, :, :],
                                (len(self.robot_vertices),) + direction.shape)
            zero = np.zeros(d.shape[:2])
            gripper_vertex.append(np.stack([d[..., 0], d[..., 1],
                                            r[..., 0] * d[..., 0] + r[..., 1] * d[..., 1],
                                            r[..., 0] * d[..., 1] - r[..., 1] * d[..., 0],
                                            zero, zero, zero, zero,
                                            zero - off[None, :]]).reshape(9, -1))
        w = self.world_vertices[:, None, :]
        world_vertex = []
        for direction, off in ((self.robot_edge_normal, self.robot_offset_normal),
                               (self.robot_edge_tangent, self.robot_offset_tangent)):
            d = np.broadcast_to(direction[None, :, :],
                                (len(self.world_vertices),) + direction.shape)
            zero = np.zeros(d.shape[:2])
            world_vertex.append(np.stack([zero, zero,
                                          w[..., 0] * d[..., 0] + w[..., 1] * d[..., 1],
                                          w[..., 1] * d[..., 0] - w[..., 0] * d[..., 1],
                                          -d[..., 0], -d[..., 0], d[..., 1], -d[..., 1],
                                          zero - off[None, :]]).reshape(9, -1))
        return np.ascontiguousarray(np.stack([np.concatenate([gripper_vertex[0], world_vertex[0]],
                                                             axis=1),
                                              np.concatenate([gripper_vertex[1], world_vertex[1]],
                                                             axis=1)]))

    def pair_values(self, configs: np.ndarray) -> np.ndarray:
        """
        Signed distances and along-edge coordinates of every vertex-edge pair, as one array.

        Args:
            configs: ``(P, 3)`` configurations.

        Returns:
            ``(2, P, N)`` (``N`` = :attr:`pair_count`): ``[0, :, j]`` the signed distance of pair
            ``j`` from its edge's line, ``[1, :, j]`` the vertex's coordinate along the edge (each
            block contiguous).
        """
        configs = np.asarray(configs, dtype=float)
        # Columns (x, y, c, s, c x, s y, s x, c y, 1), written in place.
        design = np.empty((len(configs), 9))
        design[:, :2] = configs[:, :2]
        design[:, 2] = np.cos(configs[:, 2])
        design[:, 3] = np.sin(configs[:, 2])
        np.multiply(design[:, _TRIG_COLUMNS], design[:, _POSITION_COLUMNS], out=design[:, 4:8])
        design[:, 8] = 1.0
        return design @ self._pair_basis

    def split_pairs(self,
                    values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """
        Return :meth:`pair_values` ``(2, P, N)`` as the views of :meth:`pair_distances`.

        The views are ``(dist_a, along_a, dist_b, along_b)``.
        """
        dist, along = values
        split = self.pair_count_a
        shape_a = (values.shape[1], len(self.robot_vertices), len(self.world_edge_start))
        shape_b = (values.shape[1], len(self.world_vertices), len(self.robot_edge_start))
        return (dist[:, :split].reshape(shape_a), along[:, :split].reshape(shape_a),
                dist[:, split:].reshape(shape_b), along[:, split:].reshape(shape_b))

    def pair_distances(self,
                       configs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
        """
        Signed distances and along-edge coordinates of every vertex-edge pair.

        Args:
            configs: ``(P, 3)`` configurations.

        Returns:
            ``(dist_a, along_a, dist_b, along_b)``: ``(P, Vr, Ew)`` for gripper vertices against
            world edges and ``(P, Vw, Er)`` for world vertices against gripper edges (views of
            one :meth:`pair_values` array).
        """
        return self.split_pairs(self.pair_values(configs))

    def touching(self, dist: np.ndarray, along: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """
        Pairs whose vertex lies on the edge within the tolerance, or slightly beneath it.

        A vertex up to ``depth_limit`` beneath an edge still counts as touching it, so that the
        small penetrations left by linearised rotation steps are pushed out again by the solver.
        """
        tol = self.tolerance
        return (dist <= tol) & (dist >= -self.depth_limit) & (along >= -tol) & (along <= lengths
                                                                                + tol)

    def touching_pairs(self, values: np.ndarray, at_ends: bool = False
                       ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
        """
        Return the contacts.

        The :meth:`touching` pairs of both kinds where the polygons touch along the edge.

        An edge's line does not bound its polygon beyond the edge's ends, so a vertex near a corner
        can be within the tolerance of (or a little beneath) the line of an edge it does not touch.
        A touching pair is therefore a contact only

        * when its vertex is inside the edge's polygon: if the edge is the vertex's nearest (the
          one a penetration is pushed out along);
        * else, if it is within the tolerance of the line and, within :data:`CORNER_REACH` of the
          edge's ends, the line separates the polygons there: neither neighbour of the vertex on
          its own polygon lies further beneath the line than the vertex itself, by more than the
          tolerance plus the drop of an edge tilted by :data:`FLAT_ANGLE` (so that edges lying on
          each other touch at both ends).

        Where two corners meet, this keeps the two edges that bound them (which one holds is the
        simulator's choice, see :meth:`ForwardSimulator._corner_rows
        <rcerrt_ros.planning.forward_model.ForwardSimulator._corner_rows>`) and drops the two whose
        lines cut through the other polygon.

        Only pairs close to an edge's line are gathered and checked along the edge (a few of
        thousands).

        Args:
            values: ``(2, P, N)`` :meth:`pair_values`.
            at_ends: Also return which contacts lie within :data:`CORNER_REACH` of an end of their
                edge.

        Returns:
            The particles and flat pair numbers (see :attr:`pair_count`) of the touching pairs,
            ordered by particle, then pair (as ``np.nonzero`` of the ``(P, N)`` mask gives them);
            with ``at_ends``, also the mask.
        """
        dist, along = values
        tol = self.tolerance
        flat = np.flatnonzero((dist <= tol) & (dist >= -self.depth_limit))
        particle, pair = np.divmod(flat, self.pair_count)
        gap, position = dist.take(flat), along.take(flat)
        length = self.pair_edge_length[pair]
        within = self.touching(gap, position, length).nonzero()[0]
        particle, pair, gap, position, length = (particle[within], pair[within], gap[within],
                                                 position[within],
                                                 length[within])
        # Away from the edge's ends and within the tolerance of its line, a vertex touches the
        # edge.
        near_end = (position < CORNER_REACH) | (position > length - CORNER_REACH)
        check = (near_end | (gap < -tol)).nonzero()[0]
        if check.size == 0:
            return (particle, pair, near_end) if at_ends else (particle, pair)
        gap, checked = gap[check], pair[check]
        base = (flat[within[check]] - checked)[:, None]
        # Inside the polygon (beneath every edge's line): the nearest edge only.
        deepest = dist.take(base + self._pair_polygon[checked]).max(axis=1)
        # Outside it: within the tolerance of a line that separates (a vertex past a corner,
        # beneath the line of an edge it is not on, touches nothing there).
        separating = (dist.take(base + self._pair_neighbours[checked])
                      >= gap[:, None] - self._neighbour_slack[checked]).all(axis=1)
        dropped = check[~np.where(deepest < 0.0, gap >= deepest, (gap >= -tol) & separating)]
        if dropped.size:
            kept = np.ones(particle.size, dtype=bool)
            kept[dropped] = False
            particle, pair, near_end = particle[kept], pair[kept], near_end[kept]
        return (particle, pair, near_end) if at_ends else (particle, pair)

    def split_kinds(self, particle: np.ndarray, pair: np.ndarray
                    ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray],
                               tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """
        Return the flat pairs of each kind as index lists, each in the order given.

        The kinds are ``(particle, gripper vertex, world edge)`` and ``(particle, world vertex,
        gripper edge)``.
        """
        kind_b = pair >= self.pair_count_a
        pair_a, pair_b = pair[~kind_b], pair[kind_b]
        return ((particle[~kind_b], self.pair_vertex[pair_a], self.pair_edge[pair_a]),
                (particle[kind_b], self.pair_vertex[pair_b], self.pair_edge[pair_b]))

    def penetration(self, dist_a: np.ndarray, dist_b: np.ndarray) -> np.ndarray:
        """
        Deepest penetration per particle [m] of a vertex inside a convex polygon.

        See :meth:`distance_penetration`.
        """
        inside_world = _polygon_maximum(dist_a, self._world_stride, self._world_starts)
        inside_robot = _polygon_maximum(dist_b, self._robot_stride, self._robot_starts)
        depth = -np.minimum(inside_world.min(axis=(1, 2)), inside_robot.min(axis=(1, 2)))
        return np.maximum(depth, 0.0)

    def distance_penetration(self, dist: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """
        Return :meth:`penetration` of every particle (or the particles ``rows``) from distances.

        The distances ``(P, N)`` are block 0 of :meth:`pair_values`.
        """
        if rows is not None and len(rows) < len(dist):
            dist = dist.take(rows, axis=0)
        if self._one_layout:
            # The same maxima and minima as penetration's, over both kinds at once.
            inside = _polygon_maximum(dist.reshape(len(dist), -1, len(self.world_edge_start)),
                                      self._world_stride,
                                      self._world_starts)
            return np.maximum(-inside.min(axis=(1, 2)), 0.0)
        split = self.pair_count_a
        dist_a = dist[:, :split].reshape(len(dist), len(self.robot_vertices),
                                         len(self.world_edge_start))
        dist_b = dist[:, split:].reshape(len(dist), len(self.world_vertices),
                                         len(self.robot_edge_start))
        return self.penetration(dist_a, dist_b)

    def separation(self, configs: np.ndarray) -> np.ndarray:
        """
        Separating-axis distance of every (gripper shape, world body) pair.

        Returns:
            ``(P, S, B)``: the largest gap along any edge normal of either polygon; negative when
            the two convex polygons overlap (then its magnitude bounds the overlap depth).
        """
        dist_a, _, dist_b, _ = self.pair_distances(configs)
        # Gap of a gripper shape beyond a world edge: its closest vertex's distance to that edge.
        gap_a = np.minimum.reduceat(dist_a, self._robot_starts, axis=1)           # (P, S, Ew)
        gap_a = np.maximum.reduceat(gap_a, self._world_starts, axis=2)            # (P, S, B)
        gap_b = np.minimum.reduceat(dist_b, self._world_starts, axis=1)           # (P, B, Er)
        gap_b = np.maximum.reduceat(gap_b, self._robot_starts, axis=2)            # (P, B, S)
        return np.maximum(gap_a, np.swapaxes(gap_b, 1, 2))

    def in_collision(self, configs: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """
        Whether any gripper shape overlaps a world body by more than ``margin``.

        Exact for convex polygons.
        """
        return (self.separation(configs) < -margin).any(axis=(1, 2))

    # ------------------------------------------------------------------ contact state
    def summarize(self, configs: np.ndarray, values: np.ndarray | None = None,
                  with_penetration: bool = True,
                  contacts: tuple[np.ndarray, np.ndarray] | None = None) -> ContactSummary:
        """
        Contact state bits.

        Per-surface normals and (optionally, else zeros) penetration of each configuration.

        Args:
            configs: ``(P, 3)`` configurations.
            values: Their :meth:`pair_values`, when already known.
            with_penetration: Also compute the deepest penetration (else zeros).
            contacts: Their :meth:`touching_pairs`, when already known.
        """
        if values is None:
            values = self.pair_values(configs)
        count = configs.shape[0]
        bits = np.zeros((count, len(self.robot_surfaces), len(self.world_surfaces)), dtype=bool)
        normals = np.zeros((count, len(self.robot_surfaces), 2))
        if contacts is None:
            contacts = self.touching_pairs(values)
        gripper_vertex, world_vertex = self.split_kinds(*contacts)
        p, v, e = gripper_vertex
        if p.size:
            normal_world = self.world_edge_normal[e]
            normal_gripper = rotate_vectors(-configs[p, 2], normal_world)
            robot = self._robot_surface(self.robot_vertex_shape[v], normal_gripper)
            bits[p, robot, self.world_edge_surface[e]] = True
            np.add.at(normals, (p, robot), normal_gripper)
        p, w, e = world_vertex
        if p.size:
            normal_gripper = -self.robot_edge_normal[e]
            normal_world = rotate_vectors(configs[p, 2], normal_gripper)
            candidates = self.world_vertex_edges[w]
            scores = np.einsum('nck,nk->nc', self.world_edge_normal[candidates], normal_world)
            world_edge = candidates[np.arange(len(w)), np.argmax(scores, axis=1)]
            robot = self._robot_surface(self.robot_edge_shape[e], normal_gripper)
            bits[p, robot, self.world_edge_surface[world_edge]] = True
            np.add.at(normals, (p, robot), normal_gripper)
        depth = self.distance_penetration(values[0]) if with_penetration else np.zeros(count)
        return ContactSummary(bits, normals, depth)

    def side_surfaces(self, sensor_index: int, normal_gripper: np.ndarray) -> np.ndarray:
        """
        Robot surface ids of the sides of one pad that gripper-frame normals ``(N, 2)`` point at.

        :func:`classify_side` with the model's inward normals.
        """
        return self.sensor_surface_ids[sensor_index][
            np.argmax(normal_gripper @ self._sensor_inward[sensor_index].T, axis=1)]

    def _robot_surface(self, shapes: np.ndarray, normal_gripper: np.ndarray) -> np.ndarray:
        """
        Return the robot surface ids of contacts on the given shapes with the given normals.

        The normals are in the gripper frame.
        """
        surface = self.shape_surface[shapes].copy()
        sensors = self.shape_sensor[shapes]
        for index in range(len(self._sensor_inward)):
            mask = sensors == index
            if mask.any():
                surface[mask] = self.side_surfaces(index, normal_gripper[mask])
        return surface

    def sensed_sides(self, bits: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """
        Return the observable signature.

        Per sensor in contact, the one side its net force points at.

        A pad measures one net force, so however many of its faces touch, the executor reports one
        side: the side of the summed contact normals (:func:`classify_side`), as modelled here.

        Args:
            bits: ``(P, NR, NW)`` contact states.
            normals: ``(P, NR, 2)`` summed gripper-frame normals per robot surface.

        Returns:
            ``(P, NR)`` booleans, at most one side set per sensor.
        """
        sensed = np.zeros(bits.shape[:2], dtype=bool)
        for index, ids in enumerate(self.sensor_surface_ids):
            touching = bits[:, ids, :].any(axis=(1, 2))
            if not touching.any():
                continue
            sensed[touching.nonzero()[0],
                   self.side_surfaces(index, normals[touching][:, ids].sum(axis=1))] = True
        return sensed

    def sensor_normal(self, sensor_index: int, normals: np.ndarray) -> np.ndarray:
        """
        Return the unit net contact normal (gripper frame) of one sensor.

        It is made from the per-surface normals ``(..., NR, 2)``.
        """
        total = normals[..., self.sensor_surface_ids[sensor_index], :].sum(axis=-2)
        norm = np.linalg.norm(total, axis=-1, keepdims=True)
        return np.where(norm > 1e-12, total / np.maximum(norm, 1e-12), 0.0)

    def wedged_pads(self, bits: np.ndarray) -> np.ndarray:
        """
        Whether a sensor pad touches two surfaces of one world body (it sits on a corner).

        Args:
            bits: ``(NR, NW)`` one contact state, or ``(P, NR, NW)`` one per particle.

        Returns:
            A boolean, or ``(P,)`` booleans.
        """
        bits = np.asarray(bits)
        states = bits.reshape((-1,) + bits.shape[-2:])
        wedged = np.zeros(len(states), dtype=bool)
        for ids in self.sensor_surface_ids:
            touched = states[:, ids, :].any(axis=1).astype(int)               # (P, NW)
            wedged |= (touched @ self._surface_body_onehot > 1).any(axis=1)
        return wedged.reshape(bits.shape[:-2]) if bits.ndim > 2 else bool(wedged[0])

    def has_silent_contact(self, bits: np.ndarray) -> np.ndarray:
        """Whether a palm or finger body touches the world, per particle."""
        return (np.any(bits, axis=2) & ~self.is_sensor_surface).any(axis=1)

    def describe_pairs(self, bits: np.ndarray) -> list[tuple[str, str]]:
        """Return the (robot surface, world surface) names set in one particle's bit matrix."""
        return [(self.robot_surfaces[r], self.world_surfaces[w]) for r, w in zip(*bits.nonzero())]


def _common_count(ranges: list[tuple[int, int]]) -> int | None:
    """Return the edge count every polygon of ``ranges`` has, or None when they differ."""
    counts = {count for _, count in ranges}
    return counts.pop() if len(counts) == 1 else None


def _polygon_maximum(dist: np.ndarray, stride: int | None, starts: np.ndarray) -> np.ndarray:
    """
    Return the maximum of ``dist`` ``(..., E)`` over each polygon's edges: ``(..., polygons)``.

    The edges of a polygon are a contiguous range starting at ``starts``. When every polygon has
    ``stride`` edges (boxes: 4), the maximum is taken over strided views, without the slower
    ``np.maximum.reduceat``.
    """
    if stride is None:
        return np.maximum.reduceat(dist, starts, axis=-1)
    result = dist[..., 0::stride]
    for offset in range(1, stride):
        result = np.maximum(result, dist[..., offset::stride])
    return result


def _ranges(counts: list[int]) -> list[tuple[int, int]]:
    """(start, count) of consecutive blocks of the given sizes."""
    starts = np.cumsum([0] + counts[:-1])
    return [(int(s), int(c)) for s, c in zip(starts, counts)]
