"""The training core every learned method shares: trajectory buffers and the batches drawn from
them, the data module, the policy module base, the online stage and checkpoints.

The methods themselves are in :mod:`activeview.algorithms`; :mod:`activeview.training.fit` runs
one training end to end and logs it to MLflow (import it on its own: it loads MLflow).
"""

from activeview.training.buffer import Trajectories, TrajectoryBuffer, trajectory_weights
from activeview.training.checkpoints import CheckpointError, load_checkpoint, load_module
from activeview.training.collect import collect_trajectories
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.online import OnlineConfig, OnlineFinetuning
from activeview.training.policy_module import PolicyModule, TrainingDivergedError, evaluate_module

__all__ = [
    "CheckpointError",
    "OnlineConfig",
    "OnlineFinetuning",
    "PolicyModule",
    "TrainingDivergedError",
    "TrajectoryBuffer",
    "TrajectoryDataModule",
    "Trajectories",
    "collect_trajectories",
    "evaluate_module",
    "load_checkpoint",
    "load_module",
    "trajectory_weights",
]
