"""Triangle meshes of a floor plan's primitives, as one interleaved vertex array."""

from __future__ import annotations

import numpy as np

from activeview.world.scene import FloorPlan, Primitive

# Per-vertex floats: position (3), normal (3), colour (3), second colour (3), pattern, scale, id.
VERTEX_FLOATS = 15
CYLINDER_SEGMENTS = 16
SPHERE_RINGS, SPHERE_SEGMENTS = 8, 14

_CUBE_FACES = np.array(
    [
        # normal, then the four corners of the face (in unit-cube coordinates), counter-clockwise
        [[1, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]],
        [[-1, 0, 0], [0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]],
        [[0, 1, 0], [0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]],
        [[0, -1, 0], [0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]],
        [[0, 0, 1], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
        [[0, 0, -1], [0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]],
    ],
    dtype=np.float32,
)


def _unit_box() -> tuple[np.ndarray, np.ndarray]:
    corners = _CUBE_FACES[:, 1:]
    quads = corners[:, [0, 1, 2, 0, 2, 3]]  # two triangles per face
    normals = np.repeat(_CUBE_FACES[:, :1], 6, axis=1)
    return quads.reshape(-1, 3), normals.reshape(-1, 3)


def _unit_cylinder() -> tuple[np.ndarray, np.ndarray]:
    angles = np.linspace(0, 2 * np.pi, CYLINDER_SEGMENTS + 1)
    ring = np.stack([0.5 + 0.5 * np.cos(angles), 0.5 + 0.5 * np.sin(angles)], axis=1)
    a, b = ring[:-1], ring[1:]
    zeros, ones = np.zeros((len(a), 1)), np.ones((len(a), 1))
    side = np.stack(
        [
            np.hstack([a, zeros]),
            np.hstack([b, zeros]),
            np.hstack([b, ones]),
            np.hstack([a, zeros]),
            np.hstack([b, ones]),
            np.hstack([a, ones]),
        ],
        axis=1,
    )
    side_normals = np.concatenate([side[..., :2] - 0.5, np.zeros(side.shape[:2] + (1,))], axis=-1)
    side_normals /= np.linalg.norm(side_normals, axis=-1, keepdims=True)
    centre = np.full((len(a), 2), 0.5)
    top = np.stack([np.hstack([centre, ones]), np.hstack([a, ones]), np.hstack([b, ones])], 1)
    bottom = np.stack([np.hstack([centre, zeros]), np.hstack([b, zeros]), np.hstack([a, zeros])], 1)
    cap_normals = np.concatenate(
        [np.tile([0, 0, 1.0], (len(a), 3, 1)), np.tile([0, 0, -1.0], (len(a), 3, 1))]
    )
    positions = np.concatenate([side.reshape(-1, 3), top.reshape(-1, 3), bottom.reshape(-1, 3)])
    normals = np.concatenate([side_normals.reshape(-1, 3), cap_normals.reshape(-1, 3)])
    return positions, normals


def _unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    theta = np.linspace(0, np.pi, SPHERE_RINGS + 1)
    phi = np.linspace(0, 2 * np.pi, SPHERE_SEGMENTS + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    grid = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    a, b = grid[:-1, :-1], grid[:-1, 1:]
    c, d = grid[1:, 1:], grid[1:, :-1]
    normals = np.stack([a, d, c, a, c, b], axis=2).reshape(-1, 3)
    return 0.5 + 0.5 * normals, normals


_UNIT_MESHES = {"box": _unit_box(), "cylinder": _unit_cylinder(), "sphere": _unit_sphere()}


def primitive_vertices(primitive: Primitive) -> np.ndarray:
    """(V, VERTEX_FLOATS) float32 triangle vertices of one primitive."""
    unit_positions, unit_normals = _UNIT_MESHES[primitive.shape]
    lo, hi = np.asarray(primitive.lo), np.asarray(primitive.hi)
    extent = np.maximum(hi - lo, 1e-4)
    positions = lo + unit_positions * extent
    # Normals of a scaled shape transform by the inverse scale.
    normals = unit_normals / extent
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    attributes = np.array(
        [
            *primitive.color,
            *primitive.color2,
            primitive.pattern,
            primitive.pattern_scale,
            primitive.instance,
        ],
        dtype=np.float32,
    )
    return np.hstack([positions, normals, np.tile(attributes, (len(positions), 1))]).astype(
        np.float32
    )


def plan_vertices(plan: FloorPlan) -> tuple[np.ndarray, np.ndarray]:
    """All vertices of a plan, grouped by instance, and each instance's (first, count) range.

    The ranges let the renderer draw one object alone (for its unoccluded silhouette).
    """
    order = sorted(plan.primitives, key=lambda p: p.instance)
    chunks = [primitive_vertices(p) for p in order]
    vertices = np.concatenate(chunks)
    instances = vertices[:, -1].astype(np.int64)
    n_instances = len(plan.objects) + 1
    counts = np.bincount(instances, minlength=n_instances)
    firsts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return vertices, np.stack([firsts, counts], axis=1)
