"""The Decision Transformer policy (Chen et al. 2021) over (return-to-go, observation, action).

A window of K steps becomes 3K tokens (R_0, o_0, a_0, R_1, ...); a causal GPT predicts a_t from
the hidden state at o_t, i.e. from R_<=t, o_<=t and a_<t. Written in the style of nanoGPT.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from activeview.models.encoders import ObservationConfig, ObservationEncoder, require_keys

TOKENS_PER_STEP = 3  # return-to-go, observation, action
STEP_KEYS = ("rtg", "timestep", "action")


@dataclass(frozen=True)
class DTConfig:
    """Transformer sizes. ``context`` K steps per window, ``horizon`` T steps per episode.

    ``action_tokens``: False keeps the action tokens' places but empties them (their timestep
    embedding only), so the policy cannot read the actions in its context (beyond the paper:
    trained on a teacher's labels, the behaviour's actions in the context are inputs that the
    student's own rollouts never reproduce).

    ``dropout`` drops embeddings, residual branches and attention weights (nanoGPT's single
    rate); ``attention_dropout`` sets the attention weights' own rate (minGPT's ``attn_pdrop``,
    which the DT's reference code keeps apart), null = ``dropout``. At 0 attention may take
    ``scaled_dot_product_attention``'s fused kernels; with dropout it takes the unfused path.

    ``prune_last_block``: True computes the last block's queries, attention output and MLP at
    the observation tokens alone, the only ones whose outputs are read (keys and values still
    come from every token); a rollout's forward (``last_only``) computes the last step's alone.
    The same function with about a sixth fewer FLOPs per update at the defaults; off by
    default because its dropout draws, and so a fit's numbers, differ from earlier runs'.

    ``kv_cache``: True lets a rollout decode step by step (:meth:`DecisionTransformer.decode`),
    keeping each token's keys and values instead of recomputing the whole context at every
    step. Exact while an episode fits in the context (T <= K, the defaults); a longer one
    slides its window and recomputes. Off by default: the same function, but its matrix
    products round differently, so earlier evaluations may differ in a rare tied action.
    """

    context: int = 10
    horizon: int = 10
    n_layer: int = 3
    n_head: int = 4
    n_embd: int = 128
    dropout: float = 0.1
    attention_dropout: float | None = None
    action_tokens: bool = True
    prune_last_block: bool = False
    kv_cache: bool = False

    def __post_init__(self) -> None:
        for name in ("context", "horizon", "n_layer", "n_head", "n_embd"):
            if getattr(self, name) < 1:
                raise ValueError(f"model.dt.{name}={getattr(self, name)} must be >= 1")
        if self.context > self.horizon:
            raise ValueError(
                f"context K={self.context} is larger than the horizon T={self.horizon}: "
                "set model.dt.context <= horizon"
            )
        if self.n_embd % self.n_head:
            raise ValueError(
                f"model.dt.n_embd={self.n_embd} is not divisible by model.dt.n_head={self.n_head}: "
                "use an n_embd that is a multiple of n_head"
            )
        for name in ("dropout", "attention_dropout"):
            rate = getattr(self, name)
            if rate is not None and not 0.0 <= rate < 1.0:
                raise ValueError(f"model.dt.{name}={rate} must be in [0, 1)")

    @property
    def attention_rate(self) -> float:
        """The attention weights' dropout rate."""
        return self.dropout if self.attention_dropout is None else self.attention_dropout


@dataclass
class LayerCache:
    """One block's keys and values (B, n_head, S, head_size) of the tokens decoded so far."""

    keys: Tensor | None = None
    values: Tensor | None = None

    def extend(self, keys: Tensor, values: Tensor) -> tuple[Tensor, Tensor]:
        """Append the new tokens' keys and values; return all of them."""
        if self.keys is not None and self.values is not None:
            keys, values = torch.cat((self.keys, keys), dim=2), torch.cat((self.values, values), 2)
        self.keys, self.values = keys, values
        return keys, values

    @property
    def length(self) -> int:
        return 0 if self.keys is None else self.keys.shape[2]


class CausalSelfAttention(nn.Module):
    def __init__(self, config: DTConfig) -> None:
        super().__init__()
        self.n_head = config.n_head
        self.attention_dropout = config.attention_rate
        self.qkv = nn.Linear(config.n_embd, 3 * config.n_embd)
        self.proj = nn.Linear(config.n_embd, config.n_embd)
        self.resid_dropout = nn.Dropout(config.dropout)

    def forward(
        self,
        x: Tensor,
        attn_mask: Tensor | None,
        queries: slice | None = None,
        cache: LayerCache | None = None,
    ) -> Tensor:
        """Outputs at every token, or at the tokens ``queries`` selects; with a ``cache``, ``x``
        holds the new tokens, which also attend to the cached ones. ``attn_mask`` then holds
        the queries' rows over every key and may not be None."""
        width = x.shape[2]
        if queries is None:
            q, k, v = self.qkv(x).split(width, dim=2)
        else:
            weight, bias = self.qkv.weight, self.qkv.bias
            q = F.linear(x[:, queries], weight[:width], bias[:width])
            k, v = F.linear(x, weight[width:], bias[width:]).split(width, dim=2)
        q, k, v = (t.unflatten(2, (self.n_head, -1)).transpose(1, 2) for t in (q, k, v))
        if cache is not None:
            k, v = cache.extend(k, v)
        y = F.scaled_dot_product_attention(
            q,
            k,
            v,
            attn_mask=attn_mask,
            dropout_p=self.attention_dropout if self.training else 0.0,
            is_causal=attn_mask is None,
        )
        y = y.transpose(1, 2).contiguous().flatten(2)
        return self.resid_dropout(self.proj(y))


class MLP(nn.Module):
    def __init__(self, config: DTConfig) -> None:
        super().__init__()
        self.fc = nn.Linear(config.n_embd, 4 * config.n_embd)
        self.gelu = nn.GELU()
        self.proj = nn.Linear(4 * config.n_embd, config.n_embd)
        self.dropout = nn.Dropout(config.dropout)

    def forward(self, x: Tensor) -> Tensor:
        return self.dropout(self.proj(self.gelu(self.fc(x))))


class Block(nn.Module):
    """Pre-LN transformer block."""

    def __init__(self, config: DTConfig) -> None:
        super().__init__()
        self.ln_1 = nn.LayerNorm(config.n_embd)
        self.attn = CausalSelfAttention(config)
        self.ln_2 = nn.LayerNorm(config.n_embd)
        self.mlp = MLP(config)

    def forward(
        self,
        x: Tensor,
        attn_mask: Tensor | None,
        queries: slice | None = None,
        cache: LayerCache | None = None,
    ) -> Tensor:
        """The block at every token, or at the tokens ``queries`` selects (see the attention)."""
        attended = self.attn(self.ln_1(x), attn_mask, queries, cache)
        x = (x if queries is None else x[:, queries]) + attended
        return x + self.mlp(self.ln_2(x))


def attention_mask(mask: Tensor) -> Tensor:
    """Step mask (B, K), True = real step -> token attention mask (B, 1, 3K, 3K), True = attend.

    Causal, and no query sees a padded key; every token sees itself so that the rows of padded
    queries are not empty (their outputs are never used).
    """
    keys = mask.repeat_interleave(TOKENS_PER_STEP, dim=1)
    n = keys.shape[1]
    causal = torch.ones(n, n, dtype=torch.bool, device=mask.device).tril()
    itself = torch.eye(n, dtype=torch.bool, device=mask.device)
    return ((causal & keys[:, None, :]) | itself)[:, None]


def _init_weights(module: nn.Module) -> None:
    if isinstance(module, nn.Linear):
        nn.init.normal_(module.weight, mean=0.0, std=0.02)
        if module.bias is not None:
            nn.init.zeros_(module.bias)
    elif isinstance(module, nn.Embedding):
        nn.init.normal_(module.weight, mean=0.0, std=0.02)


class DecisionTransformer(nn.Module):
    """Batch of K-step windows -> action logits (B, K, n_actions) at the observation tokens.

    The batch holds ``rtg`` (B,K) float (raw; scaled by the horizon here), ``timestep`` (B,K)
    int64 in [0, T), ``action`` (B,K) int64, the observation keys of ``observation.keys`` as
    (B,K,...) tensors and optionally ``mask`` (B,K) bool, True = real step, padding on the left.
    Instead of the observation keys, ``observation`` (B,K,n_embd) may carry observations
    already encoded by :meth:`encode` (a rollout encodes each view once, not once per step).
    """

    def __init__(self, config: DTConfig, observation: ObservationConfig, n_actions: int = 7):
        super().__init__()
        self.config = config
        self.n_actions = n_actions
        width = config.n_embd
        self.observation = ObservationEncoder(observation, width)
        self.embed_rtg = nn.Linear(1, width)
        self.embed_action = nn.Embedding(n_actions, width)
        self.embed_timestep = nn.Embedding(config.horizon, width)
        self.ln_embed = nn.LayerNorm(width)
        self.drop = nn.Dropout(config.dropout)
        self.blocks = nn.ModuleList(Block(config) for _ in range(config.n_layer))
        self.ln_f = nn.LayerNorm(width)
        self.head = nn.Linear(width, n_actions)
        # The observation encoder keeps its own init (a timm backbone may be pretrained).
        own = (self.embed_rtg, self.embed_action, self.embed_timestep, self.blocks, self.head)
        for module in own:
            module.apply(_init_weights)
        for name, param in self.blocks.named_parameters():
            if name.endswith("proj.weight"):  # GPT-2: scale the residual projections by depth
                nn.init.normal_(param, mean=0.0, std=0.02 / math.sqrt(2 * config.n_layer))

    def encode(self, observation: Mapping[str, Tensor]) -> Tensor:
        """(N, n_embd) observation tokens of N single steps (the observation keys, (N,...))."""
        return self.observation(observation)

    def forward(self, batch: Mapping[str, Tensor], last_only: bool = False) -> Tensor:
        """(B, K, n_actions) logits, or (B, 1, n_actions) of the last step if ``last_only``."""
        encoded = "observation" in batch
        require_keys(batch, STEP_KEYS + (() if encoded else self.observation.config.keys))
        rtg = batch["rtg"]
        n_batch, steps = rtg.shape
        if steps > self.config.context:
            raise ValueError(
                f"batch has K={steps} steps, more than model.dt.context={self.config.context}: "
                "pass at most the last context steps"
            )
        mask = batch.get("mask")
        if mask is not None and (mask.dtype != torch.bool or mask.shape != rtg.shape):
            raise ValueError(
                f"batch 'mask' must be (B,K)={tuple(rtg.shape)} bool (True = real step), "
                f"got {tuple(mask.shape)} {mask.dtype}"
            )
        obs = batch["observation"] if encoded else self._encode_observations(batch, mask)
        actions = (
            self.embed_action(batch["action"])
            if self.config.action_tokens
            else torch.zeros_like(obs)
        )
        tokens = torch.stack(
            (self.embed_rtg(rtg.float()[..., None] / self.config.horizon), obs, actions), dim=2
        )
        tokens = tokens + self.embed_timestep(batch["timestep"])[:, :, None]
        x = tokens.reshape(n_batch, TOKENS_PER_STEP * steps, self.config.n_embd)
        x = self.drop(self.ln_embed(x))
        attn_mask = None if mask is None else attention_mask(mask)
        if not self.config.prune_last_block:
            for block in self.blocks:
                x = block(x, attn_mask)
            logits = self.head(self.ln_f(x[:, 1::TOKENS_PER_STEP]))
            return logits[:, -1:] if last_only else logits
        for block in self.blocks[:-1]:
            x = block(x, attn_mask)
        first = TOKENS_PER_STEP * (steps - 1) + 1 if last_only else 1
        queries = slice(first, None, TOKENS_PER_STEP)
        if attn_mask is None:
            n = x.shape[1]
            attn_mask = torch.ones(n, n, dtype=torch.bool, device=x.device).tril()
        x = self.blocks[-1](x, attn_mask[..., queries, :], queries)
        return self.head(self.ln_f(x))

    @torch.no_grad()
    def decode(self, step: Mapping[str, Tensor], t: int, cache: list[LayerCache]) -> Tensor:
        """(B, n_actions) logits at step ``t`` of episodes decoded from t = 0, no padding.

        ``step`` holds the step's ``observation`` (B, n_embd), encoded, its ``rtg`` (B,) and,
        for t > 0, ``action`` (B,), the action taken at t - 1. ``cache`` holds one
        :class:`LayerCache` per block, empty at t = 0, and gains this step's tokens. The
        logits are :meth:`forward`'s at the last step over steps 0..t, for t < context.
        """
        if not 0 <= t < self.config.context:
            raise ValueError(
                f"decode runs steps 0..{self.config.context - 1} (the context), got t={t}: "
                "run forward over the last context steps instead"
            )
        if cache[0].length != max(0, TOKENS_PER_STEP * t - 1):
            raise ValueError(
                f"decode of step {t} got a cache of {cache[0].length} tokens, not the "
                f"{max(0, TOKENS_PER_STEP * t - 1)} of steps 0..{t - 1}: decode steps in order "
                "from a new_cache()"
            )
        time = self.embed_timestep.weight
        rtg = self.embed_rtg(step["rtg"].float()[:, None] / self.config.horizon) + time[t]
        tokens = [rtg, step["observation"] + time[t]]
        if t > 0:
            action = (
                self.embed_action(step["action"])
                if self.config.action_tokens
                else torch.zeros_like(rtg)
            )
            tokens.insert(0, action + time[t - 1])
        x = self.drop(self.ln_embed(torch.stack(tokens, dim=1)))
        new, total = x.shape[1], cache[0].length + x.shape[1]
        attn_mask = torch.ones(new, total, dtype=torch.bool, device=x.device).tril(total - new)
        for block, layer in zip(self.blocks[:-1], cache[:-1], strict=True):
            x = block(x, attn_mask, cache=layer)
        # Only the observation token's output is read; the others' keys and values are kept.
        x = self.blocks[-1](x, attn_mask[-1:], slice(-1, None), cache[-1])
        return self.head(self.ln_f(x[:, 0]))

    def new_cache(self) -> list[LayerCache]:
        """An empty :class:`LayerCache` per block, for :meth:`decode`."""
        return [LayerCache() for _ in self.blocks]

    def _encode_observations(self, batch: Mapping[str, Tensor], mask: Tensor | None) -> Tensor:
        """(B, K, n_embd) observation tokens; zeros at padded steps, which are never encoded."""
        n_batch, steps = batch["rtg"].shape
        flat = {key: batch[key].flatten(0, 1) for key in self.observation.config.keys}
        # Training windows are nearly always full (K = T): then no gathering copy of the views.
        if mask is None or bool(mask.all()):
            return self.observation(flat).view(n_batch, steps, -1)
        keep = mask.flatten()
        encoded = self.observation({key: value[keep] for key, value in flat.items()})
        out = encoded.new_zeros(n_batch * steps, encoded.shape[1]).index_put((keep,), encoded)
        return out.view(n_batch, steps, -1)

    def configure_param_groups(self, weight_decay: float) -> list[dict]:
        """Optimizer groups: decay matrices; biases, norms and embeddings don't decay."""
        decay, no_decay = [], []
        for module in self.modules():
            for param in module.parameters(recurse=False):
                if not param.requires_grad:
                    continue
                matrix = param.ndim >= 2 and not isinstance(module, nn.Embedding)
                (decay if matrix else no_decay).append(param)
        return [
            {"params": decay, "weight_decay": weight_decay},
            {"params": no_decay, "weight_decay": 0.0},
        ]
