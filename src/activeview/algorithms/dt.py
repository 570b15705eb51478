"""The Decision Transformer as a LightningModule: the paper's losses, optimiser and validation.

Training minimises cross-entropy on the buffer's actions minus lambda times the entropy of the
predicted action distribution (Eq. 4, lambda = 0.1 offline); the online stage of Algorithm 1 uses
its own weight (plain cross-entropy by default). Validation rolls the greedy policy out on the
validation floor plans and logs the evaluation metrics, per category and overall.

Levers beyond the paper, all off by default: ``augmentation`` (random shift and colour
jitter of the training windows' views, :mod:`activeview.training.augmentation`);
``target_entropy``, which learns lambda as the online DT does (Zheng et al. 2022): a
temperature alpha = exp(log_alpha) weighs the entropy bonus, CE - alpha * H, and its own loss
alpha * (H - target_entropy), H detached, raises alpha while the policy's entropy is below the
target and lowers it above; and the Oracle as a teacher (``teacher_weight``), whose labels may
follow the return-to-go (``teacher_conditioning: return``, with ``return_relabel``).
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from activeview.models.decision_transformer import STEP_KEYS, DecisionTransformer, DTConfig
from activeview.models.encoders import ObservationConfig
from activeview.policies.decision_transformer import DecisionTransformerPolicy
from activeview.training.augmentation import AugmentationConfig, augment
from activeview.training.policy_module import PolicyModule, TrainingDivergedError
from activeview.utils.errors import ConfigError
from activeview.world.catalog import N_ACTIONS

TEACHER_CONDITIONING = ("none", "return")
TEACHER_SCOPES = ("buffer", "rollouts")


class DecisionTransformerModule(PolicyModule):
    """A :class:`DecisionTransformer` trained on context windows of the trajectory buffer,
    conditioned on the return to go (``policy(target_return=...)`` sets the first one).

    Args:
        dt: transformer size, context K and horizon T.
        observation: which encoders are on (each may be null) and their settings.
        learning_rate: AdamW peak learning rate, reached after ``warmup_steps``.
        weight_decay: AdamW weight decay of the matrices (not of biases, norms, embeddings).
        warmup_steps: linear warm-up from 0 to ``learning_rate``, then constant.
        entropy_weight: lambda of the offline loss CE - lambda * entropy (the paper: 0.1).
        online_entropy_weight: lambda in the online stage (Algorithm 1: plain CE, 0).
        target_return: first return-to-go at inference; null = the horizon T (the paper).
        teacher_weight: beta, beyond the paper: the cross-entropy's target is ``(1 - beta)`` on
            the buffer's action plus ``beta * softmax(Q* / teacher_temperature)``, the Oracle
            teacher's soft labels (needs ``data.teacher: oracle``); 0 = the paper's labels.
        online_teacher_weight: beta in the online stage; null = ``teacher_weight``. With
            ``teacher_weight: 0`` the offline stage is the paper's (its DT-Offline is plain
            behaviour cloning) and only the online stage is taught: every window it draws,
            the buffer's remaining offline trajectories too (see ``teacher_scope``).
        teacher_scope: ``buffer``: the teacher labels every window. ``rollouts``: only the
            windows of the student's own online rollouts (the batch's ``rollout``); the
            behaviour's trajectories keep their actions as labels, as DAgger aggregates the
            expert's data with the expert's labels, so the offline stage is behaviour cloning.
        teacher_temperature: softmax temperature of the teacher's labels, in units of return:
            near 0 spreads the label over the optimal actions only, larger values also over
            actions that are nearly as good.
        teacher_conditioning: ``none``: the teacher's labels ignore the return-to-go.
            ``return``: they are ``softmax(-|Q* - g| / teacher_temperature)`` for the step's
            return-to-go g, the actions from which the Oracle would collect g: the same labels
            as ``none`` wherever g is at least the best ``Q*``, worse actions below it, so the
            return-to-go becomes a command the policy follows.
        return_relabel: the share of training windows whose return-to-go is redrawn (0: the
            trajectories' own, the paper): one offset per window makes its first real step ask
            for a return uniform in [0, T], the steps' differences (the rewards) kept. With
            ``teacher_conditioning: return`` the teacher labels the new returns; without it the
            return-to-go carries no information (the control of that lever).
        method: the method's name in reports and run tags.
        seed: seeds dropout (and augmentation) per training step and the validation rollouts,
            so a resumed run is identical.
        augmentation: random shift and colour jitter of the training views (off by default;
            never in validation, rollouts or evaluation; refused with cached features).
        target_entropy: null = the fixed lambdas above (the paper). A number (nats) learns the
            entropy weight instead, offline and online alike (as the online DT), starting at
            ``entropy_weight``: it rises while the policy's mean entropy is below the target
            and falls above, so the online stage keeps exploring where a fixed lambda 0 lets
            the policy collapse. ``online_entropy_weight`` is then unused. The entropy of 7
            actions lies in [0, log 7 = 1.95]: a target must lie strictly inside, e.g.
            ``0.5 * log 7 = 0.97`` (ODT's -|A| is for continuous actions; below 0 it would
            only drive alpha to 0).
        temperature_learning_rate: Adam learning rate of log alpha, without warm-up or
            weight decay. Adam moves log alpha by about this much per step: ODT's 1e-4 suits
            its 10^5 updates; the default 1e-3 lets alpha change several-fold within the
            10^3 to 10^4 updates of this project's recipes.
        fused_optimizer: AdamW's fused kernel (one pass per parameter) instead of torch's
            per-tensor loop, its CPU default: the same update rounded differently, so a fit's
            numbers move within its noise; off by default so that earlier runs
            repeat. Gradients are then clipped here, as Lightning would clip them without
            mixed precision (its mixed-precision plugin refuses a fused optimizer, which
            may unscale fp16 gradients itself); clipping under ``16-mixed``'s grad scaler is
            refused.
    """

    conditions_on_return = True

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
        teacher_weight: float = 0.0,
        teacher_temperature: float = 0.1,
        online_teacher_weight: float | None = None,
        teacher_scope: str = "buffer",
        method: str = "dt",
        seed: int = 0,
        augmentation: AugmentationConfig = AugmentationConfig(),
        target_entropy: float | None = None,
        temperature_learning_rate: float = 1e-3,
        teacher_conditioning: str = "none",
        return_relabel: float = 0.0,
        fused_optimizer: bool = False,
    ) -> None:
        super().__init__()
        for name, value in (
            ("entropy_weight", entropy_weight),
            ("online_entropy_weight", online_entropy_weight),
        ):
            if value < 0:
                raise ValueError(f"model.{name} (lambda) must be >= 0, got {value}")
        for name, value in (
            ("teacher_weight", teacher_weight),
            ("online_teacher_weight", online_teacher_weight),
        ):
            if value is not None and not 0.0 <= value <= 1.0:
                raise ValueError(f"model.{name} (beta) must lie in [0, 1], got {value}")
        if not teacher_temperature > 0:
            raise ValueError(
                f"model.teacher_temperature must be positive, got {teacher_temperature}"
            )
        if learning_rate <= 0:
            raise ValueError(f"model.learning_rate must be positive, got {learning_rate}")
        if warmup_steps < 0:
            raise ValueError(f"model.warmup_steps must be >= 0, got {warmup_steps}")
        check_target_entropy(target_entropy, entropy_weight, temperature_learning_rate)
        check_teacher_settings(
            teacher_conditioning,
            teacher_scope,
            max(teacher_weight, online_teacher_weight or 0.0),
            return_relabel,
        )
        augmentation.check_keys(observation.keys)
        self.save_hyperparameters()
        # hparams may hold the configs as plain dicts (LightningCLI records what it parsed).
        self.dt_config = dt
        self.observation_config = observation
        self.augmentation = augmentation
        self.model = DecisionTransformer(dt, observation)
        # Outside self.model: the exported network and the paper's checkpoints stay the same.
        self.log_temperature = (
            None
            if target_entropy is None
            else nn.Parameter(torch.tensor(math.log(entropy_weight)))
        )

    @property
    def horizon(self) -> int:
        return self.dt_config.horizon

    @property
    def context(self) -> int:
        return self.dt_config.context

    @property
    def entropy_lambda(self) -> float | Tensor:
        """The entropy weight of this stage: fixed, or the learned alpha (detached)."""
        if self.log_temperature is not None:
            return self.log_temperature.detach().exp()
        return self.hparams.online_entropy_weight if self.online else self.hparams.entropy_weight

    @property
    def teacher_beta(self) -> float:
        """The teacher's weight in this stage's labels."""
        return self.stage_value(self.hparams.teacher_weight, self.hparams.online_teacher_weight)

    @property
    def needs_teacher(self) -> bool:
        return max(self.hparams.teacher_weight, self.hparams.online_teacher_weight or 0.0) > 0

    def temperature_loss(self, entropy: Tensor) -> Tensor:
        """alpha * (H - target), H detached: its gradient moves alpha only (0 when fixed)."""
        if self.log_temperature is None:
            return entropy.new_zeros(())
        gap = entropy.detach() - self.hparams.target_entropy
        return self.log_temperature.exp() * gap

    def policy(
        self, temperature: float = 0.0, target_return: float | None = None
    ) -> DecisionTransformerPolicy:
        """``target_return`` overrides the module's first return-to-go (the online rollouts'
        exploration return, ``online.target_return``)."""
        first = self.hparams.target_return if target_return is None else target_return
        return DecisionTransformerPolicy(self.model, first, temperature)

    def exported_network(self) -> tuple[nn.Module, tuple[str, ...]]:
        return self.model, (*STEP_KEYS, *self.observation_keys, "mask")

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> torch.Tensor:
        batch = augment(batch, self.augmentation)
        batch = relabel_returns(batch, self.hparams.return_relabel, self.horizon)
        logits = self.model(batch)
        mask = batch["mask"]
        log_probs = F.log_softmax(logits[mask].float(), dim=-1)
        labels = self.action_labels(batch, log_probs.shape[-1])
        cross_entropy = -(labels * log_probs).sum(dim=-1).mean()
        entropy = -(log_probs.exp() * log_probs).sum(dim=-1).mean()
        loss = cross_entropy - self.entropy_lambda * entropy
        if not torch.isfinite(loss):
            raise TrainingDivergedError(
                f"the loss is {loss.item()} at global step {self.global_step} (epoch "
                f"{self.current_epoch}): lower model.learning_rate or raise "
                "trainer.gradient_clip_val, then resume from the last checkpoint"
            )
        accuracy = (log_probs.argmax(dim=-1) == batch["action"][mask]).float().mean()
        metrics = {
            "train/loss": loss,
            "train/cross_entropy": cross_entropy,
            "train/entropy": entropy,
            "train/accuracy": accuracy,
        }
        if self.log_temperature is not None:
            metrics["train/entropy_temperature"] = self.entropy_lambda
        self.log_step_metrics(metrics, batch_size=int(mask.shape[0]))
        return loss + self.temperature_loss(entropy)

    def action_labels(self, batch: dict[str, torch.Tensor], n_actions: int) -> torch.Tensor:
        """(M, A) target distributions of the real steps: the buffer's actions, mixed with
        the teacher's soft labels by ``teacher_weight``."""
        mask = batch["mask"]
        labels = F.one_hot(batch["action"][mask], n_actions).float()
        beta = self.teacher_beta
        if beta == 0:
            return labels
        if "teacher_q" not in batch:
            raise ConfigError(
                f"model.teacher_weight={beta} needs the teacher's action values in the batch: "
                "set data.teacher: oracle"
            )
        values = batch["teacher_q"][mask].float()
        if self.hparams.teacher_conditioning == "return":
            # Equals values - g where g exceeds every value: the softmax is then the same.
            values = -(values - batch["rtg"][mask].float()[:, None]).abs()
        teacher = F.softmax(values / self.hparams.teacher_temperature, -1)
        if self.hparams.teacher_scope == "rollouts":
            taught = batch["rollout"][:, None].expand(mask.shape)[mask]
            beta = beta * taught.float()[:, None]
        return (1.0 - beta) * labels + beta * teacher

    def configure_optimizers(self) -> dict[str, Any]:
        groups = self.model.configure_param_groups(self.hparams.weight_decay)
        warmup = partial(warmup_fraction, warmup_steps=self.hparams.warmup_steps)
        schedules = [warmup] * len(groups)
        if self.log_temperature is not None:
            # ODT's own Adam for the temperature, as a group of the one optimiser. Gradient
            # clipping scales its gradient with the model's; Adam's step barely depends on it.
            groups.append(
                {
                    "params": [self.log_temperature],
                    "lr": self.hparams.temperature_learning_rate,
                    "betas": (0.9, 0.999),
                    "weight_decay": 0.0,
                }
            )
            schedules.append(constant_fraction)
        optimizer = torch.optim.AdamW(
            groups,
            lr=self.hparams.learning_rate,
            betas=(0.9, 0.95),
            fused=True if self.hparams.fused_optimizer else None,  # None: torch's default
        )
        schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, schedules)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}

    def configure_gradient_clipping(
        self,
        optimizer: torch.optim.Optimizer,
        gradient_clip_val: float | None = None,
        gradient_clip_algorithm: str | None = None,
    ) -> None:
        if not self.hparams.fused_optimizer:
            super().configure_gradient_clipping(
                optimizer, gradient_clip_val, gradient_clip_algorithm
            )
            return
        if not gradient_clip_val:
            return
        if getattr(self.trainer.precision_plugin, "scaler", None) is not None:
            raise ConfigError(
                "model.fused_optimizer: true cannot clip gradients under a grad scaler "
                f"(trainer.precision={self.trainer.precision}): use bf16-mixed or 32-true, "
                "trainer.gradient_clip_val null, or model.fused_optimizer: false"
            )
        parameters = [p for group in optimizer.param_groups for p in group["params"]]
        if gradient_clip_algorithm == "value":
            torch.nn.utils.clip_grad_value_(parameters, gradient_clip_val)
        else:
            torch.nn.utils.clip_grad_norm_(parameters, gradient_clip_val)


def warmup_fraction(step: int, warmup_steps: int) -> float:
    """Learning-rate multiplier of the linear warm-up (1 after ``warmup_steps``)."""
    return min(1.0, (step + 1) / max(1, warmup_steps))


def constant_fraction(step: int) -> float:
    return 1.0


def relabel_returns(batch: dict[str, Tensor], share: float, horizon: int) -> dict[str, Tensor]:
    """A copy of the window batch in which about ``share`` of the windows ask for a new return:
    their returns-to-go move by one offset per window, so that the first real step's is uniform
    in [0, horizon]; padded steps stay 0."""
    if share == 0:
        return batch
    rtg, mask = batch["rtg"], batch["mask"]
    windows = rtg.shape[0]
    chosen = torch.rand(windows, device=rtg.device) < share
    first = rtg.gather(1, mask.int().argmax(dim=1, keepdim=True))
    command = torch.rand(windows, 1, device=rtg.device) * horizon
    moved = torch.where(mask, rtg - first + command, torch.zeros_like(rtg))
    return dict(batch) | {"rtg": torch.where(chosen[:, None], moved, rtg)}


def check_teacher_settings(
    conditioning: str, scope: str, teacher_weight: float, relabel: float
) -> None:
    """Known settings; return-following labels need the teacher."""
    for name, value, known in (
        ("teacher_conditioning", conditioning, TEACHER_CONDITIONING),
        ("teacher_scope", scope, TEACHER_SCOPES),
    ):
        if value not in known:
            raise ConfigError(f"model.{name}={value!r} is not one of {', '.join(known)}")
    if conditioning == "return" and teacher_weight == 0:
        raise ConfigError(
            "model.teacher_conditioning: return shapes the teacher's labels: set "
            "model.teacher_weight (or model.online_teacher_weight) > 0 and data.teacher: oracle"
        )
    if not 0.0 <= relabel <= 1.0:
        raise ConfigError(f"model.return_relabel must lie in [0, 1], got {relabel}")


def check_target_entropy(
    target_entropy: float | None, entropy_weight: float, learning_rate: float
) -> None:
    """A learned temperature needs a reachable target and a positive start (lambda)."""
    if target_entropy is None:
        return
    ceiling = math.log(N_ACTIONS)
    if not 0.0 < target_entropy < ceiling:
        raise ConfigError(
            f"model.target_entropy={target_entropy} is out of reach: the entropy of "
            f"{N_ACTIONS} actions lies in [0, log {N_ACTIONS} = {ceiling:.3f}]; use a value "
            f"inside, e.g. {0.5 * ceiling:.3f} (half the maximum), or null for a fixed lambda"
        )
    if entropy_weight <= 0:
        raise ConfigError(
            "model.target_entropy learns the entropy weight starting at model.entropy_weight: "
            f"set model.entropy_weight > 0, got {entropy_weight}"
        )
    if learning_rate <= 0:
        raise ConfigError(f"model.temperature_learning_rate must be positive, got {learning_rate}")
