"""PNG figures: the views along one episode, one object's reward over a floor plan, the
distribution of episode rewards of several policies (the paper's Figure 3), a DT's reward
against its target return, and the study's charts (grouped bars with error bars, points with
intervals).

Figures are built on ``matplotlib.figure.Figure`` directly (Agg canvas, no pyplot state) with
fixed pixel sizes, so they render identically in headless runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from activeview.data.bank import SceneBank
from activeview.envs.batched import DEFAULT_MAX_DEPTH
from activeview.evaluation.diagnostics import RTGCurve
from activeview.evaluation.metrics import Histogram
from activeview.evaluation.rollout import Rollout
from activeview.utils.errors import ConfigError
from activeview.world.catalog import ACTION_NAMES, OBJECT_CLASSES

DPI = 100
GT_COLOUR = "lime"
DETECTION_COLOUR = "red"


def plot_episode(
    bank: SceneBank,
    records: Rollout,
    index: int,
    path: str | Path,
    panel_height: int = 160,
    max_depth: float = DEFAULT_MAX_DEPTH,
) -> Path:
    """Strip of the RGB (top) and depth (bottom) views of episode ``index`` of ``records``.

    Every RGB frame shows the target's ground-truth box (green), the detector's (dashed red), the
    action that led there and the reward at that pose (the start frame's is not collected).
    The PNG is ``(T + 1) * panel_width`` by ``2 * panel_height`` pixels, where
    ``panel_width = round(panel_height * W / H)`` keeps the views' aspect ratio.
    """
    poses = records.pose[index]
    slot = int(bank.episodes.slot[records.episode[index]])
    height, width = bank.image_size
    panel_width = round(panel_height * width / height)
    n_frames = poses.size
    # One depth scale for the whole strip, stretched to what this episode actually sees.
    depth_range = min(max_depth, float(bank.depth[poses].max()))
    fig = Figure(figsize=(n_frames * panel_width / DPI, 2 * panel_height / DPI), dpi=DPI)
    for t, pose in enumerate(poses):
        rgb_ax = fig.add_axes((t / n_frames, 0.5, 1 / n_frames, 0.5))
        depth_ax = fig.add_axes((t / n_frames, 0.0, 1 / n_frames, 0.5))
        rgb_ax.imshow(bank.rgb[pose], aspect="auto", interpolation="nearest")
        depth = np.clip(bank.depth[pose].astype(np.float32), 0.0, max_depth)
        depth_ax.imshow(depth, cmap="viridis", vmin=0.0, vmax=depth_range, aspect="auto")
        _draw_box(rgb_ax, bank.gt_box[pose, slot], width, height, GT_COLOUR)
        _draw_box(rgb_ax, bank.target_box[pose, slot], width, height, DETECTION_COLOUR, "dashed")
        moved_by = "start" if t == 0 else ACTION_NAMES[records.action[index, t - 1]]
        rgb_ax.text(
            0.03,
            0.97,
            f"t={t} {moved_by}\nr={bank.reward[pose, slot]:.2f}",
            transform=rgb_ax.transAxes,
            va="top",
            fontsize=7,
            color="white",
            bbox={"facecolor": "black", "alpha": 0.6, "pad": 1.5, "linewidth": 0},
        )
        rgb_ax.set_axis_off()
        depth_ax.set_axis_off()
    return _save(fig, path)


def plot_reward_map(
    bank: SceneBank, plan: int, slot: int, path: str | Path, size: int = 480
) -> Path:
    """Reward of object ``slot`` over floor plan ``plan``: per grid cell the best reward over
    all headings; cells without a pose (unreachable) are grey, the object is a star.

    The PNG is ``size`` by ``size`` pixels.
    """
    object_class = int(bank.object_class[plan, slot])
    if object_class < 0:
        raise ConfigError(f"slot {slot} of plan {bank.plan_names[plan]!r} holds no object")
    poses = bank.plan_poses(plan)
    cells = bank.pose_cell[poses].astype(np.int64)
    grid = np.full(cells.max(axis=0) + 1, np.nan)
    np.fmax.at(grid, (cells[:, 0], cells[:, 1]), bank.reward[poses, slot])
    # The bank stores cells and metric positions, not the grid's origin: fit the affine map.
    xy1 = np.column_stack([bank.pose_xy[poses], np.ones(len(cells))])
    to_cell = np.linalg.lstsq(xy1, cells.astype(np.float64), rcond=None)[0]
    row, col = np.append(bank.object_xyz[plan, slot, :2], 1.0) @ to_cell

    fig = Figure(figsize=(size / DPI, size / DPI), dpi=DPI)
    ax = fig.add_subplot()
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="0.8")
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", cmap=cmap, vmin=0.0, vmax=1.0)
    # Objects stand against walls, often outside the grid of reachable cells: do not clip them.
    ax.plot(col, row, "*", markersize=16, color="cyan", markeredgecolor="black", clip_on=False)
    ax.set_xlabel("grid column")
    ax.set_ylabel("grid row")
    ax.set_title(f"{bank.plan_names[plan]}: {OBJECT_CLASSES[object_class]}", fontsize=9)
    fig.colorbar(image, ax=ax, label="reward (max over headings)")
    return _save(fig, path)


def plot_reward_histograms(
    histograms: Mapping[str, Histogram], path: str | Path, size: tuple[int, int] = (640, 400)
) -> Path:
    """Share of episodes per episode-reward bin, one group of bars per named histogram."""
    fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    ax = fig.add_subplot()
    width = 0.8 / max(1, len(histograms))
    for i, (name, histogram) in enumerate(histograms.items()):
        counts = np.asarray(histogram.counts, dtype=np.float64)
        left = np.asarray(histogram.edges[:-1], dtype=np.float64)
        ax.bar(left + 0.1 + (i + 0.5) * width, counts / max(1.0, counts.sum()), width, label=name)
    ax.set_xlabel("episode reward")
    ax.set_ylabel("share of episodes")
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_grouped_bars(
    groups: Sequence[str],
    series: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    path: str | Path,
    ylabel: str,
) -> Path:
    """Bars per group and series (``name -> (means, stds)``) with std error bars; a NaN mean is
    marked with an x at zero, a NaN std draws no error bar."""
    fig = Figure(figsize=(max(6.4, 1.2 * len(groups) * max(1, len(series)) / 3), 4.0), dpi=DPI)
    ax = fig.add_subplot()
    width = 0.8 / max(1, len(series))
    x = np.arange(len(groups))
    for i, (name, (means, stds)) in enumerate(series.items()):
        means = np.asarray(means, dtype=np.float64)
        offset = x - 0.4 + (i + 0.5) * width
        ax.bar(offset, np.nan_to_num(means), width, yerr=np.nan_to_num(stds), label=name, capsize=2)
        gone = np.isnan(means)
        ax.plot(offset[gone], np.zeros(gone.sum()), "kx", markersize=6)
    ax.set_xticks(x, list(groups))
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_intervals(
    names: Sequence[str],
    points: Sequence[tuple[float, float, float]],
    path: str | Path,
    xlabel: str,
    reference: Sequence[float] | None = None,
    reference_label: str = "reference",
    no_effect: float | None = None,
) -> Path:
    """One row per name: a (point, low, high) interval; ``reference`` values as diamonds,
    with a line at 1 (ratios); a line at ``no_effect`` (0 for differences) if given."""
    fig = Figure(figsize=(6.4, 0.35 * len(names) + 1.2), dpi=DPI)
    ax = fig.add_subplot()
    y = np.arange(len(names))[::-1]
    point, low, high = np.array(points, dtype=np.float64).reshape(-1, 3).T
    errors = np.nan_to_num(np.stack([point - low, high - point]))
    ax.errorbar(point, y, xerr=errors, fmt="o", capsize=3, label="this reproduction")
    if reference is not None:
        ax.plot(reference, y, "D", color="tab:orange", label=reference_label)
        ax.axvline(1.0, color="0.6", lw=0.8)
        ax.legend(fontsize=7)
    if no_effect is not None:
        ax.axvline(no_effect, color="0.6", lw=0.8)
    ax.set_yticks(y, list(names))
    ax.set_xlabel(xlabel)
    fig.tight_layout()  # room for long method names left of the axes
    return _save(fig, path)


def plot_rtg_curve(curve: RTGCurve, path: str | Path, size: tuple[int, int] = (640, 400)) -> Path:
    """Mean validation return against the target return (the first return-to-go), with the
    Expert's mean return on the same episodes as a horizontal line; the title gives the
    Spearman correlation, the paired rise from the first target to the last with its 95 %
    interval, and how many steps fall beyond noise."""
    fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    ax = fig.add_subplot()
    ax.plot(curve.targets, curve.reward_mean, "o-", label="greedy policy")
    ax.axhline(curve.expert_reward_mean, color="tab:orange", ls="--", label="Expert")
    ax.set_xlabel("target return (first return-to-go)")
    ax.set_ylabel("mean episode reward (val)")
    title = f"Spearman {curve.spearman:.2f}"
    if curve.rise is not None:
        title += f", rise {curve.rise.text(signed=True)}, steps down beyond noise: {curve.drops}"
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_rtg_curves(
    targets: np.ndarray,
    curves: Mapping[str, np.ndarray],
    path: str | Path,
    size: tuple[int, int] = (640, 400),
) -> Path:
    """Several policies' RTG curves: per name, the mean over its (seeds, targets) rewards with
    the band between the lowest and highest seed."""
    fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    ax = fig.add_subplot()
    for name, rewards in curves.items():
        (line,) = ax.plot(targets, rewards.mean(axis=0), "o-", label=f"{name} ({len(rewards)})")
        ax.fill_between(
            targets, rewards.min(axis=0), rewards.max(axis=0), color=line.get_color(), alpha=0.2
        )
    ax.set_xlabel("target return (first return-to-go)")
    ax.set_ylabel("mean episode reward (val)")
    ax.set_title("RTG curves: mean over seeds, band from lowest to highest")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _draw_box(
    ax: Axes, box: np.ndarray, width: int, height: int, colour: str, style: str = "solid"
) -> None:
    if not box.any():
        return
    x0, y0, x1, y1 = box * np.array([width, height, width, height])
    # Pixel centres are at integer coordinates, so the image spans [-0.5, size - 0.5].
    ax.add_patch(
        Rectangle(
            (x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, edgecolor=colour, ls=style, lw=1.2
        )
    )


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path
