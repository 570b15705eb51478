"""The Decision Transformer as a LightningModule: the paper's losses, optimiser and validation.

Training minimises cross-entropy on the buffer's actions minus lambda times the entropy of the
predicted action distribution (Eq. 4, lambda = 0.1 offline); the online stage of Algorithm 1 uses
its own weight (plain cross-entropy by default). Validation rolls the greedy policy out on the
validation floor plans and logs the evaluation metrics, per category and overall.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from activeview.models.decision_transformer import STEP_KEYS, DecisionTransformer, DTConfig
from activeview.models.encoders import ObservationConfig
from activeview.policies.decision_transformer import DecisionTransformerPolicy
from activeview.training.policy_module import PolicyModule, TrainingDivergedError


class DecisionTransformerModule(PolicyModule):
    """A :class:`DecisionTransformer` trained on context windows of the trajectory buffer,
    conditioned on the return to go (``policy_for_return`` sets the first one).

    Args:
        dt: transformer size, context K and horizon T.
        observation: which encoders are on (each may be null) and their settings.
        learning_rate: AdamW peak learning rate, reached after ``warmup_steps``.
        weight_decay: AdamW weight decay of the matrices (not of biases, norms, embeddings).
        warmup_steps: linear warm-up from 0 to ``learning_rate``, then constant.
        entropy_weight: lambda of the offline loss CE - lambda * entropy (the paper: 0.1).
        online_entropy_weight: lambda in the online stage (Algorithm 1: plain CE, 0).
        target_return: first return-to-go at inference; null = the horizon T (the paper).
        method: the method's name in reports and run tags.
        seed: seeds dropout per training step and the validation rollouts, so a resumed run
            is identical.
    """

    conditioned_on_return = True

    def __init__(
        self,
        dt: DTConfig = DTConfig(),
        observation: ObservationConfig = ObservationConfig(),
        learning_rate: float = 3e-4,
        weight_decay: float = 0.1,
        warmup_steps: int = 100,
        entropy_weight: float = 0.1,
        online_entropy_weight: float = 0.0,
        target_return: float | None = None,
        method: str = "dt",
        seed: int = 0,
    ) -> None:
        super().__init__()
        for name, value in (
            ("entropy_weight", entropy_weight),
            ("online_entropy_weight", online_entropy_weight),
        ):
            if value < 0:
                raise ValueError(f"model.{name} (lambda) must be >= 0, got {value}")
        if learning_rate <= 0:
            raise ValueError(f"model.learning_rate must be positive, got {learning_rate}")
        if warmup_steps < 0:
            raise ValueError(f"model.warmup_steps must be >= 0, got {warmup_steps}")
        self.save_hyperparameters()
        # hparams may hold the configs as plain dicts (LightningCLI records what it parsed).
        self.dt_config = dt
        self.observation_config = observation
        self.model = DecisionTransformer(dt, observation)

    @property
    def horizon(self) -> int:
        return self.dt_config.horizon

    @property
    def context(self) -> int:
        return self.dt_config.context

    @property
    def entropy_lambda(self) -> float:
        return self.hparams.online_entropy_weight if self.online else self.hparams.entropy_weight

    def policy(self, temperature: float = 0.0) -> DecisionTransformerPolicy:
        return DecisionTransformerPolicy(self.model, self.hparams.target_return, temperature)

    def policy_for_return(self, target_return: float) -> DecisionTransformerPolicy:
        return DecisionTransformerPolicy(self.model, target_return)

    def exported_network(self) -> tuple[nn.Module, tuple[str, ...]]:
        return self.model, (*STEP_KEYS, *self.observation_keys, "mask")

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> torch.Tensor:
        logits = self.model(batch)
        mask = batch["mask"]
        log_probs = F.log_softmax(logits[mask].float(), dim=-1)
        cross_entropy = F.nll_loss(log_probs, batch["action"][mask])
        entropy = -(log_probs.exp() * log_probs).sum(dim=-1).mean()
        loss = cross_entropy - self.entropy_lambda * entropy
        if not torch.isfinite(loss):
            raise TrainingDivergedError(
                f"the loss is {loss.item()} at global step {self.global_step} (epoch "
                f"{self.current_epoch}): lower model.learning_rate or raise "
                "trainer.gradient_clip_val, then resume from the last checkpoint"
            )
        accuracy = (log_probs.argmax(dim=-1) == batch["action"][mask]).float().mean()
        self.log_dict(
            {
                "train/loss": loss,
                "train/cross_entropy": cross_entropy,
                "train/entropy": entropy,
                "train/accuracy": accuracy,
            },
            prog_bar=True,
            batch_size=int(mask.shape[0]),
        )
        return loss

    def configure_optimizers(self) -> dict[str, Any]:
        groups = self.model.configure_param_groups(self.hparams.weight_decay)
        optimizer = torch.optim.AdamW(groups, lr=self.hparams.learning_rate, betas=(0.9, 0.95))
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer, partial(warmup_fraction, warmup_steps=self.hparams.warmup_steps)
        )
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}


def warmup_fraction(step: int, warmup_steps: int) -> float:
    """Learning-rate multiplier of the linear warm-up (1 after ``warmup_steps``)."""
    return min(1.0, (step + 1) / max(1, warmup_steps))
