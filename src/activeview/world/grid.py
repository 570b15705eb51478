"""The discrete pose space of a floor plan: reachable grid cells x headings, and the transitions.

A cell is free when a disc of the robot's radius at its centre touches neither a wall nor a
blocking footprint; the reachable cells are the largest 4-connected set of free cells. Moves go to
the neighbouring cell (of 8) whose direction is closest to the move's direction; a diagonal move
also needs both cells beside it free, so the robot never cuts a corner. A blocked move stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from activeview.world.catalog import N_ACTIONS, Action
from activeview.world.config import GridConfig
from activeview.world.scene import FloorPlan

# Direction of each move action relative to the heading, in multiples of 90 degrees.
_MOVE_QUARTERS = {
    Action.MOVE_AHEAD: 0,
    Action.MOVE_LEFT: 1,
    Action.MOVE_BACK: 2,
    Action.MOVE_RIGHT: 3,
}


@dataclass(frozen=True)
class PoseGraph:
    """Reachable poses of one floor plan; pose ``i`` is cell ``i // n_headings``."""

    free: np.ndarray  # (rows, cols) bool: reachable cells
    cells: np.ndarray  # (n_cells, 2) int16 (row, col) of every reachable cell, row-major
    n_headings: int
    cell_size: float
    next_pose: np.ndarray  # (P, 7) int32

    @property
    def n_poses(self) -> int:
        return int(self.cells.shape[0]) * self.n_headings

    @property
    def pose_cell(self) -> np.ndarray:
        return np.repeat(self.cells, self.n_headings, axis=0)

    @property
    def pose_heading(self) -> np.ndarray:
        return np.tile(np.arange(self.n_headings, dtype=np.int8), self.cells.shape[0])

    @property
    def pose_xy(self) -> np.ndarray:
        """(P, 2) float32 metric position of every pose (the centre of its cell)."""
        centres = (self.cells[:, ::-1].astype(np.float32) + 0.5) * self.cell_size
        return np.repeat(centres, self.n_headings, axis=0)

    @property
    def pose_yaw(self) -> np.ndarray:
        return self.pose_heading.astype(np.float32) * np.float32(2 * np.pi / self.n_headings)


def free_cells(plan: FloorPlan, grid: GridConfig) -> np.ndarray:
    """(rows, cols) bool: cells whose robot disc is clear of walls and blocking footprints."""
    width, depth = plan.size
    cols, rows = int(width // grid.cell_size), int(depth // grid.cell_size)
    xs = (np.arange(cols) + 0.5) * grid.cell_size
    ys = (np.arange(rows) + 0.5) * grid.cell_size
    px, py = np.meshgrid(xs, ys)
    r = grid.robot_radius
    inside = (px > r) & (px < width - r) & (py > r) & (py < depth - r)
    boxes = plan.blocking_footprints()
    dx = np.maximum(np.maximum(boxes[:, 0, None, None] - px, 0.0), px - boxes[:, 2, None, None])
    dy = np.maximum(np.maximum(boxes[:, 1, None, None] - py, 0.0), py - boxes[:, 3, None, None])
    clear = (np.hypot(dx, dy) > r).all(axis=0)
    return inside & clear


def largest_component(free: np.ndarray) -> np.ndarray:
    labels, count = ndimage.label(free)
    if count == 0:
        return free
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (1 + int(np.argmax(sizes)))


def move_offsets(n_headings: int) -> np.ndarray:
    """(n_headings, 4, 2) (drow, dcol) of MoveAhead, MoveLeft, MoveBack, MoveRight per heading."""
    headings = np.arange(n_headings)[:, None]
    quarters = np.arange(4)[None, :]
    angle = headings * (2 * np.pi / n_headings) + quarters * (np.pi / 2)
    octant = np.round(angle / (np.pi / 4)) * (np.pi / 4)
    return np.stack([np.round(np.sin(octant)), np.round(np.cos(octant))], axis=-1).astype(int)


def build_pose_graph(plan: FloorPlan, grid: GridConfig) -> PoseGraph:
    free = largest_component(free_cells(plan, grid))
    rows, cols = free.shape
    cells = np.argwhere(free).astype(np.int16)
    n, h = len(cells), grid.n_headings
    cell_id = np.full(free.shape, -1, dtype=np.int64)
    cell_id[cells[:, 0], cells[:, 1]] = np.arange(n)

    pose = np.arange(n * h)
    next_pose = np.repeat(pose[:, None], N_ACTIONS, axis=1).astype(np.int32)
    heading = pose % h
    next_pose[:, Action.ROTATE_LEFT] = pose - heading + (heading + 1) % h
    next_pose[:, Action.ROTATE_RIGHT] = pose - heading + (heading - 1) % h

    offsets = move_offsets(h)[heading]  # (P, 4, 2)
    cell = cells[pose // h].astype(np.int64)

    def reachable(r: np.ndarray, c: np.ndarray) -> np.ndarray:
        ok = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        return ok & free[np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)]

    for action, quarter in _MOVE_QUARTERS.items():
        dr, dc = offsets[:, quarter, 0], offsets[:, quarter, 1]
        r, c = cell[:, 0] + dr, cell[:, 1] + dc
        ok = (
            reachable(r, c)
            & reachable(cell[:, 0] + dr, cell[:, 1])
            & reachable(cell[:, 0], cell[:, 1] + dc)
        )
        target = cell_id[np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)] * h + heading
        next_pose[:, action] = np.where(ok, target, pose)
    return PoseGraph(free, cells, h, grid.cell_size, next_pose)
