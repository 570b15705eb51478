"""The methods of the paper's tables and its published numbers, typed in from the paper.

Source: Ding et al., "Learning to View: Decision Transformers for Active Object Detection",
Table I ("Detection results of different motion policies": recall, precision and episode reward
mean +- std per room category, AI2-THOR, T = 10) and Table II ("Ablation study of observation
space", DT-Online-Expert). The paper's rewards come from another world and detector (AI2-THOR,
DETR), so only ratios to the Expert are compared with ours, never absolute rewards.
"""

from __future__ import annotations

from dataclasses import dataclass

from activeview.policies import REFERENCE_POLICIES

# Table I's rows in the paper's order (the ``method`` tag of a run), then the Oracle, which the
# paper has not: the exact optimum of the world, the upper bound for every policy.
METHOD_NAMES: dict[str, str] = {
    "random": "Random",
    "expert": "Expert",
    "reinforce": "REINFORCE",
    "dqn": "DQN",
    "sac": "SAC",
    "cql-dqn-offline": "CQL-DQN-Offline",
    "cql-sac-offline": "CQL-SAC-Offline",
    "dt-offline": "DT-Offline",
    "cql-dqn-online": "CQL-DQN-Online",
    "cql-sac-online": "CQL-SAC-Online",
    "dt-online-random": "DT-Online-Random",
    "dt-online-expert": "DT-Online-Expert",
    "oracle": "Oracle",
}
LEARNED_METHODS = tuple(name for name in METHOD_NAMES if name not in REFERENCE_POLICIES)
# Figure 3's policies: the distribution of episode rewards.
FIGURE_3_METHODS = ("random", "expert", "dt-online-random", "dt-online-expert")
PAPER_CATEGORIES = ("bathroom", "bedroom", "kitchen", "living_room")

# Table II's columns in the paper's order: the observation parts DT-Online-Expert is trained on.
ABLATION_VARIANTS: dict[str, str] = {
    "without-both": "w/o Both",
    "without-depth": "w/o Depth",
    "without-rgb": "w/o RGB",
    "rgb+depth": "Depth+RGB",
}


@dataclass(frozen=True)
class PaperCell:
    recall: float
    precision: float
    reward: float
    reward_std: float


def _row(*values: float) -> dict[str, PaperCell]:
    cells = [PaperCell(*values[i : i + 4]) for i in range(0, 16, 4)]
    return dict(zip(PAPER_CATEGORIES, cells, strict=True))


# Table I: per category (bathroom, bedroom, kitchen, living room) recall, precision, reward, std.
TABLE_I: dict[str, dict[str, PaperCell]] = {
    "random": _row(
        0.332, 0.374, 4.03, 0.10, 0.254, 0.300, 3.58, 0.09,
        0.246, 0.297, 3.59, 0.11, 0.260, 0.325, 3.60, 0.15,
    ),
    "expert": _row(
        0.554, 0.828, 6.10, 0.16, 0.466, 0.867, 5.62, 0.19,
        0.385, 0.755, 5.66, 0.01, 0.500, 0.853, 5.59, 0.21,
    ),
    "reinforce": _row(
        0.567, 0.832, 6.24, 0.21, 0.441, 0.837, 5.43, 0.18,
        0.376, 0.764, 5.66, 0.14, 0.532, 0.869, 5.70, 0.17,
    ),
    "dqn": _row(
        0.570, 0.826, 6.15, 0.23, 0.402, 0.815, 5.20, 0.30,
        0.381, 0.742, 5.12, 0.28, 0.461, 0.827, 5.59, 0.26,
    ),
    "sac": _row(
        0.535, 0.814, 6.45, 0.30, 0.442, 0.861, 5.55, 0.47,
        0.373, 0.731, 5.33, 0.23, 0.487, 0.823, 5.73, 0.23,
    ),
    "cql-dqn-offline": _row(
        0.535, 0.824, 6.44, 0.19, 0.456, 0.852, 5.56, 0.29,
        0.331, 0.693, 5.35, 0.31, 0.320, 0.754, 5.10, 0.23,
    ),
    "cql-sac-offline": _row(
        0.563, 0.837, 6.17, 0.46, 0.418, 0.824, 5.28, 0.24,
        0.314, 0.703, 5.35, 0.97, 0.481, 0.832, 5.41, 1.40,
    ),
    "dt-offline": _row(
        0.546, 0.821, 6.12, 0.29, 0.472, 0.859, 5.62, 0.15,
        0.392, 0.742, 5.74, 0.18, 0.515, 0.848, 5.67, 0.23,
    ),
    "cql-dqn-online": _row(
        0.560, 0.831, 6.21, 0.19, 0.435, 0.853, 5.46, 0.32,
        0.392, 0.748, 5.15, 0.16, 0.463, 0.832, 5.51, 0.34,
    ),
    "cql-sac-online": _row(
        0.552, 0.811, 6.11, 0.34, 0.452, 0.871, 5.65, 1.35,
        0.371, 0.750, 5.72, 0.31, 0.503, 0.849, 5.68, 0.37,
    ),
    "dt-online-random": _row(
        0.672, 0.875, 6.93, 0.19, 0.478, 0.853, 5.82, 0.14,
        0.369, 0.743, 5.69, 0.20, 0.510, 0.851, 6.10, 0.19,
    ),
    "dt-online-expert": _row(
        0.734, 0.901, 7.80, 0.10, 0.785, 0.907, 6.86, 0.21,
        0.692, 0.876, 6.96, 0.08, 0.779, 0.898, 6.75, 0.27,
    ),
}  # fmt: skip

# Table II: DT-Online-Expert's reward (mean, std) per category and observation variant.
TABLE_II: dict[str, dict[str, tuple[float, float]]] = {
    "bathroom": {
        "without-both": (6.10, 0.14),
        "without-depth": (6.14, 0.17),
        "without-rgb": (7.75, 0.12),
        "rgb+depth": (7.80, 0.10),
    },
    "bedroom": {
        "without-both": (5.72, 0.17),
        "without-depth": (5.70, 0.21),
        "without-rgb": (6.84, 0.13),
        "rgb+depth": (6.86, 0.21),
    },
    "kitchen": {
        "without-both": (5.58, 0.08),
        "without-depth": (5.61, 0.05),
        "without-rgb": (6.95, 0.15),
        "rgb+depth": (6.96, 0.08),
    },
    "living_room": {
        "without-both": (5.52, 0.13),
        "without-depth": (5.52, 0.18),
        "without-rgb": (6.75, 0.21),
        "rgb+depth": (6.75, 0.27),
    },
}


def paper_ratio_to_expert(method: str, category: str) -> float:
    """The paper's reward of ``method`` in ``category`` over the Expert's (Table I)."""
    return TABLE_I[method][category].reward / TABLE_I["expert"][category].reward
