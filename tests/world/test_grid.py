import numpy as np
import pytest

from activeview.world.catalog import Action
from activeview.world.config import WorldConfig
from activeview.world.floorplan import generate_floorplan
from activeview.world.grid import build_pose_graph, move_offsets

CONFIG = WorldConfig()


@pytest.fixture(scope="module", params=["bathroom", "living_room"])
def graph(request):
    plan = generate_floorplan(CONFIG, request.param, "train", 0)
    return plan, build_pose_graph(plan, CONFIG.grid)


def test_rotations_are_inverse_and_cycle(graph):
    _, g = graph
    poses = np.arange(g.n_poses)
    left, right = g.next_pose[:, Action.ROTATE_LEFT], g.next_pose[:, Action.ROTATE_RIGHT]
    assert (right[left] == poses).all() and (left[right] == poses).all()
    p = poses
    for _ in range(g.n_headings):
        p = left[p]
    assert (p == poses).all()


def test_transitions_stay_in_the_reachable_set_and_stop_stays(graph):
    _, g = graph
    assert g.next_pose.min() >= 0 and g.next_pose.max() < g.n_poses
    assert (g.next_pose[:, Action.STOP] == np.arange(g.n_poses)).all()
    moved = g.pose_cell[g.next_pose[:, Action.MOVE_AHEAD]]
    step = np.abs(moved.astype(int) - g.pose_cell.astype(int))
    assert step.max() <= 1


def test_blocked_moves_keep_the_pose(graph):
    _, g = graph
    offsets = move_offsets(g.n_headings)[g.pose_heading, 0]
    target = g.pose_cell.astype(int) + offsets
    rows, cols = g.free.shape
    inside = (target[:, 0] >= 0) & (target[:, 0] < rows) & (target[:, 1] >= 0)
    inside &= target[:, 1] < cols
    blocked = ~inside.copy()
    blocked[inside] = ~g.free[target[inside, 0], target[inside, 1]]
    ahead = g.next_pose[:, Action.MOVE_AHEAD]
    assert blocked.any()
    assert (ahead[blocked] == np.arange(g.n_poses)[blocked]).all()


def test_moves_are_reversible_and_keep_the_heading(graph):
    _, g = graph
    poses = np.arange(g.n_poses)
    ahead = g.next_pose[:, Action.MOVE_AHEAD]
    moved = ahead != poses
    assert (g.pose_heading[ahead] == g.pose_heading).all()
    assert (g.next_pose[ahead[moved], Action.MOVE_BACK] == poses[moved]).all()
    left = g.next_pose[:, Action.MOVE_LEFT]
    strafed = left != poses
    assert (g.next_pose[left[strafed], Action.MOVE_RIGHT] == poses[strafed]).all()


def test_reachable_cells_keep_the_robot_clear_of_furniture(graph):
    plan, g = graph
    xy = g.pose_xy[:: g.n_headings]
    for x0, y0, x1, y1 in plan.blocking_footprints():
        dx = np.maximum(np.maximum(x0 - xy[:, 0], 0), xy[:, 0] - x1)
        dy = np.maximum(np.maximum(y0 - xy[:, 1], 0), xy[:, 1] - y1)
        assert (np.hypot(dx, dy) > CONFIG.grid.robot_radius).all()


def test_headings_map_to_the_nearest_grid_direction():
    offsets = move_offsets(12)[:, 0]
    assert offsets[0].tolist() == [0, 1]  # yaw 0: +x, one column right
    assert offsets[3].tolist() == [1, 0]  # yaw 90: +y, one row up
    assert offsets[1].tolist() == offsets[2].tolist() == [1, 1]  # 30 and 60 degrees: diagonal
