"""Batched motion policies and the registry that names them for evaluation."""

from activeview.policies.base import Policy, Seed
from activeview.policies.heuristic import ExpertPolicy, RandomPolicy, expert_actions
from activeview.policies.oracle import OraclePolicy, TargetGraph, solve_finite_horizon, target_graph
from activeview.utils.errors import ConfigError

POLICIES = {"random": RandomPolicy, "expert": ExpertPolicy, "oracle": OraclePolicy}
# Evaluated as they are, nothing to train: the bounds every learned policy is compared with.
REFERENCE_POLICIES = tuple(POLICIES)


def make_policy(name: str) -> Policy:
    """A fresh policy by name: one of :data:`POLICIES`."""
    if name not in POLICIES:
        raise ConfigError(f"unknown policy {name!r}: expected one of {', '.join(POLICIES)}")
    return POLICIES[name]()


__all__ = [
    "POLICIES",
    "REFERENCE_POLICIES",
    "ExpertPolicy",
    "OraclePolicy",
    "Policy",
    "RandomPolicy",
    "Seed",
    "TargetGraph",
    "expert_actions",
    "make_policy",
    "solve_finite_horizon",
    "target_graph",
]
