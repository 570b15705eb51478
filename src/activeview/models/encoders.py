"""Observation encoders: the rgb view, the depth view and the target's detection -> one token.

The configs are plain frozen dataclasses so that LightningCLI can build them from YAML. Image
encoders take views of any size and resize them to ``image_size`` themselves.
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from urllib.parse import urlparse

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from activeview.data.features import CACHED, FEATURE_ENCODERS, FEATURE_MODALITY, FEATURE_WIDTH
from activeview.world.catalog import OBJECT_CLASSES

CNN = "cnn"
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
# The env's target observation: the detector's normalised box (x0, y0, x1, y1) and score (all zero
# = not detected), then the target's visible box in the view (all zero = not in view).
TARGET_FEATURES = 9
SCORE = 4


@dataclass(frozen=True)
class ImageEncoderConfig:
    """One image encoder: the small CPU-friendly ``"cnn"`` or any timm model name.

    ``channels`` are the widths of the CNN's conv blocks (ignored by timm backbones): the first
    block downsamples by ``stem_stride`` (a ``stem_stride`` x ``stem_stride`` patch conv for
    strides above 2, a 3x3 conv below), each later one by 2. The default is the encoder every
    checkpoint so far was trained with; ``stem_stride: 4, channels: [16, 32, 64]`` (with
    ``observation.fuse_rgbd``) does a twentieth of its convolution work at 64 px
    (scripts/bench_train.py --anchor d3rlpy) with the same policy on the quickstart, 3 seeds
    (configs/ablation/quickstart_levers.yaml).
    ``pretrained`` loads timm's weights from the local cache only; ``weights`` loads a local
    state dict (``.pth``/``.safetensors``) into the timm backbone.
    ``cached:<encoder>`` (``cached:detector`` for RGB: the shipped detector's pooled maps;
    ``cached:depth-grid`` for depth: a grid of mean and nearest depth) reads that frozen
    encoder's features, computed once per view of the dataset (``activeview dataset
    features``), through a trainable ``features``-wide projection: no pixels in training.
    """

    backbone: str = CNN
    channels: tuple[int, ...] = (32, 64, 64, 128)
    stem_stride: int = 2
    image_size: int = 64
    features: int = 128
    pretrained: bool = False
    weights: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(self.channels))
        if self.image_size < 16:
            raise ValueError(f"image_size={self.image_size} is too small: use image_size >= 16")
        if not self.channels or min(self.channels) < 1:
            raise ValueError(f"channels={self.channels} must be a non-empty tuple of positive ints")
        if self.features < 1:
            raise ValueError(f"features={self.features} must be positive")
        if self.stem_stride < 1:
            raise ValueError(f"stem_stride={self.stem_stride} must be >= 1 (2 halves the view)")
        if self.cached is not None:
            if self.cached not in FEATURE_ENCODERS:
                names = ", ".join(CACHED + name for name in FEATURE_ENCODERS)
                raise ValueError(f"unknown cached encoder '{self.backbone}': use one of {names}")
            return
        if self.backbone == CNN:
            if self.pretrained or self.weights is not None:
                raise ValueError(
                    "pretrained/weights apply to timm backbones only: the 'cnn' backbone trains "
                    "from scratch (set pretrained: false, weights: null)"
                )
            if self.cnn_output_size() < 1:
                raise ValueError(
                    f"channels={self.channels} with stem_stride={self.stem_stride} shrink a "
                    f"{self.image_size} px view to nothing: use fewer blocks, a smaller "
                    "stem_stride or a larger image_size"
                )
            return
        import timm

        if not timm.is_model(self.backbone):
            raise ValueError(
                f"unknown image backbone '{self.backbone}': use 'cnn' or a timm model name "
                "(list them with timm.list_models('*resnet*'))"
            )

    @property
    def cached(self) -> str | None:
        """The frozen encoder of a ``cached:<encoder>`` backbone, else ``None``."""
        return self.backbone.removeprefix(CACHED) if self.backbone.startswith(CACHED) else None

    def cnn_blocks(self) -> list[tuple[int, int, int, int]]:
        """(width, kernel, stride, padding) of each of the CNN's conv blocks."""
        blocks = []
        for index, width in enumerate(self.channels):
            stride = self.stem_stride if index == 0 else 2
            kernel = max(3, stride)
            blocks.append((width, kernel, stride, (kernel - stride + 1) // 2))
        return blocks

    def cnn_output_size(self) -> int:
        """Height (= width) of the CNN's last feature map."""
        size = self.image_size
        for _, kernel, stride, padding in self.cnn_blocks():
            size = (size + 2 * padding - kernel) // stride + 1
        return size


@dataclass(frozen=True)
class TargetEncoderConfig:
    """MLP over the target's boxes and detection score (plus a derived "detected" flag)."""

    hidden: int = 64
    features: int = 64

    def __post_init__(self) -> None:
        if self.hidden < 1 or self.features < 1:
            raise ValueError(f"target hidden={self.hidden}, features={self.features} must be > 0")


@dataclass(frozen=True)
class ObservationConfig:
    """Which parts of the env observation the policy sees. ``None`` turns a part off.

    ``fuse_rgbd``: with both views on, one encoder built from ``rgb`` reads the RGB-D stack (4
    channels; ``depth`` then only switches depth on), half the image work of two encoders.
    ``false`` gives each view its own encoder (the paper's layout).

    ``channels_last``: the views are stacked channels-last (NHWC) for the image encoders, whose
    convolutions then run in that layout. The same function, rounded differently. On CPU it
    trains the default encoders (64 px, widths 32-64-64-128) 1.4-1.5x faster; with narrower or
    smaller encoders the group norms' slower channels-last kernels outweigh the convolutions'
    gain, so the 32 px quickstart configs set false (NCHW, the layout of every end-to-end fit
    before this key existed). Measured by scripts/bench_train.py (README, *Benchmarks*).
    """

    rgb: ImageEncoderConfig | None = field(default_factory=ImageEncoderConfig)
    depth: ImageEncoderConfig | None = field(default_factory=ImageEncoderConfig)
    target: TargetEncoderConfig | None = field(default_factory=TargetEncoderConfig)
    target_class: bool = True
    max_depth: float = 10.0
    fuse_rgbd: bool = False
    channels_last: bool = True

    def __post_init__(self) -> None:
        if self.rgb is None and self.depth is None and self.target is None:
            raise ValueError(
                "no observation encoder enabled: set at least one of observation.rgb, "
                "observation.depth, observation.target"
            )
        if self.max_depth <= 0:
            raise ValueError(f"observation.max_depth={self.max_depth} must be positive (metres)")
        for modality, part in (("rgb", self.rgb), ("depth", self.depth)):
            if part is not None and part.cached is not None:
                if FEATURE_MODALITY[part.cached] != modality:
                    raise ValueError(
                        f"observation.{modality}.backbone '{part.backbone}' encodes "
                        f"{FEATURE_MODALITY[part.cached]} views: use it for observation."
                        f"{FEATURE_MODALITY[part.cached]}"
                    )
                if self.fuse_rgbd:
                    raise ValueError(
                        "observation.fuse_rgbd reads pixels: set it false with a cached backbone"
                    )

    @property
    def fused(self) -> bool:
        """Whether one encoder reads RGB and depth together."""
        return self.fuse_rgbd and self.rgb is not None and self.depth is not None

    @property
    def keys(self) -> tuple[str, ...]:
        """The batch keys the encoder reads, in a fixed order."""
        enabled = (
            (_view_key("rgb", self.rgb), self.rgb is not None),
            (_view_key("depth", self.depth), self.depth is not None),
            ("target", self.target is not None),
            ("target_class", self.target_class),
        )
        return tuple(key for key, on in enabled if on)

    @property
    def name(self) -> str:
        """A short id of the observation set, e.g. ``"rgb+depth+target+class"``."""
        return "+".join(key.removeprefix("target_") for key in self.keys)


def _view_key(modality: str, config: ImageEncoderConfig | None) -> str:
    """A view's batch key: the modality, or ``cached:<encoder>`` for cached features."""
    if config is None or config.cached is None:
        return modality
    return config.backbone


def require_keys(batch: Mapping[str, Tensor], keys: Sequence[str]) -> None:
    """Raise a KeyError naming the first of ``keys`` missing from ``batch``."""
    for key in keys:
        if key not in batch:
            raise KeyError(
                f"batch has no '{key}': the model reads {', '.join(keys)}; add the key to the "
                "batch or turn its encoder off in the observation config"
            )


def _cached_weights(name: str) -> str | None:
    """The local file of timm's pretrained weights for ``name``, if downloaded before."""
    import timm
    from huggingface_hub import try_to_load_from_cache

    cfg = timm.models.get_pretrained_cfg(name)
    if cfg is None:
        return None
    if cfg.hf_hub_id:
        repo, _, revision = cfg.hf_hub_id.partition("@")
        filenames = [cfg.hf_hub_filename] if cfg.hf_hub_filename else []
        for filename in filenames or ["model.safetensors", "pytorch_model.bin"]:
            path = try_to_load_from_cache(repo, filename, revision=revision or None)
            if isinstance(path, str):
                return path
    if cfg.url:
        filename = os.path.basename(urlparse(cfg.url).path)
        path = os.path.join(torch.hub.get_dir(), "checkpoints", filename)
        if os.path.isfile(path):
            return path
    return None


def _as_tuple(names: str | Sequence[str] | None) -> tuple[str, ...]:
    if names is None:
        return ()
    return (names,) if isinstance(names, str) else tuple(names)


def _load_backbone_weights(backbone: nn.Module, path: str, name: str, in_chans: int) -> None:
    """Strictly load a state dict into a headless timm model, adapting the stem's channels."""
    import timm

    if not os.path.isfile(path):
        raise ValueError(f"weights file '{path}' of backbone '{name}' does not exist")
    try:
        state = timm.models.load_state_dict(path)
    except Exception as error:
        raise ValueError(f"cannot read weights file '{path}': {error}") from error
    # timm's per-architecture filter remaps original checkpoints, resizes position embeddings.
    remap = getattr(
        importlib.import_module(type(backbone).__module__), "checkpoint_filter_fn", None
    )
    try:
        state = state if remap is None else remap(state, backbone)
    except Exception as error:
        raise ValueError(f"weights '{path}' do not fit timm model '{name}': {error}") from error
    cfg = backbone.pretrained_cfg
    for classifier in _as_tuple(cfg.get("classifier")):  # the model is built headless
        state.pop(f"{classifier}.weight", None)
        state.pop(f"{classifier}.bias", None)
    for conv in _as_tuple(cfg.get("first_conv")):
        key = f"{conv}.weight"
        if key in state and state[key].ndim == 4 and state[key].shape[1] != in_chans:
            state[key] = timm.models.adapt_input_conv(in_chans, state[key])
    try:
        backbone.load_state_dict(state)
    except RuntimeError as error:
        summary = " ".join(str(error).split())[:300]
        raise ValueError(f"weights '{path}' do not fit timm model '{name}': {summary}") from error


def _timm_backbone(config: ImageEncoderConfig, in_chans: int) -> nn.Module:
    import timm

    cfg = timm.models.get_pretrained_cfg(config.backbone)
    # Models with a fixed input size (ViTs: position embeddings) are built for image_size.
    size = {"img_size": config.image_size} if cfg is not None and cfg.fixed_input_size else {}
    backbone = timm.create_model(
        config.backbone, pretrained=False, in_chans=in_chans, num_classes=0, **size
    )
    path = config.weights
    if path is None and config.pretrained:
        path = _cached_weights(config.backbone)
        if path is None:
            raise ValueError(
                f"timm has no locally cached weights for '{config.backbone}' (no downloads at run "
                "time): pass weights: <local path> or set pretrained: false"
            )
    if path is not None:
        _load_backbone_weights(backbone, path, config.backbone, in_chans)
    return backbone


def _cnn(config: ImageEncoderConfig, in_chans: int) -> tuple[nn.Module, int]:
    """Conv blocks (a ``stem_stride`` stem, then stride 2), flattened so the head keeps where
    things are in the view."""
    layers: list[nn.Module] = []
    for width, kernel, stride, padding in config.cnn_blocks():
        layers += [
            nn.Conv2d(in_chans, width, kernel_size=kernel, stride=stride, padding=padding),
            nn.GroupNorm(math.gcd(width, 8), width),  # per sample: batch composition is irrelevant
            nn.GELU(),
        ]
        in_chans = width
    layers.append(nn.Flatten())
    return nn.Sequential(*layers), in_chans * config.cnn_output_size() ** 2


class ImageEncoder(nn.Module):
    """Views (N, C, H, W) with values in [0, scale[c]] -> features (N, config.features).

    Views are resized to ``image_size``, mapped to [0, 1] and normalised with the backbone's
    mean/std (ImageNet for the CNN) in one multiply-add; 1-channel input gets the channel
    averages as timm does, a 4th (depth) channel too. ``scale`` (default 1 per channel) lets
    raw views in, e.g. 255 for uint8 RGB, so no pass over the pixels is spent on it. A CNN
    whose stem has no padding (``stem_stride`` >= 3) folds that multiply-add into the stem's
    weights instead: the same function and gradients, and no pass over the pixels at all.
    """

    def __init__(
        self, config: ImageEncoderConfig, in_chans: int, scale: Sequence[float] | None = None
    ) -> None:
        super().__init__()
        self.config = config
        if config.backbone == CNN:
            self.backbone, width = _cnn(config, in_chans)
            mean, std = IMAGENET_MEAN, IMAGENET_STD
        else:
            self.backbone = _timm_backbone(config, in_chans)
            # Headless timm models may keep a pre-logits layer wider than num_features.
            width = getattr(self.backbone, "head_hidden_size", None) or self.backbone.num_features
            mean = self.backbone.pretrained_cfg.get("mean", IMAGENET_MEAN)
            std = self.backbone.pretrained_cfg.get("std", IMAGENET_STD)
        mean_t, std_t = torch.tensor(mean), torch.tensor(std)
        if in_chans < len(mean):
            mean_t, std_t = mean_t.mean().repeat(in_chans), std_t.mean().repeat(in_chans)
        elif in_chans > len(mean):
            extra = in_chans - len(mean)
            mean_t = torch.cat([mean_t, mean_t.mean().repeat(extra)])
            std_t = torch.cat([std_t, std_t.mean().repeat(extra)])
        range_t = torch.ones(in_chans) if scale is None else torch.tensor(scale, dtype=torch.float)
        # (x / range - mean) / std = x * gain + offset
        gain, offset = 1.0 / (range_t * std_t), -mean_t / std_t
        self.register_buffer("gain", gain.view(1, -1, 1, 1), persistent=False)
        self.register_buffer("offset", offset.view(1, -1, 1, 1), persistent=False)
        self.head = nn.Sequential(nn.Linear(width, config.features), nn.GELU())

    def forward(self, images: Tensor) -> Tensor:
        size = self.config.image_size
        dtype = compute_dtype(images.device, self.gain.dtype)
        if images.shape[-2:] != (size, size):
            # Antialiased resizing has no bfloat16 kernel on CPU: resize in float32.
            images = F.interpolate(
                images.to(torch.promote_types(images.dtype, torch.float32)),
                size=(size, size),
                mode="bilinear",
                align_corners=False,
                antialias=True,
            )
        images = images.to(dtype)
        if self.folds_normalisation:
            return self.head(self.backbone[1:](self._normalised_stem(images)))
        normalised = torch.addcmul(self.offset.to(dtype), images, self.gain.to(dtype))
        return self.head(self.backbone(normalised))

    @property
    def folds_normalisation(self) -> bool:
        """Whether the stem conv reads raw views (a CNN stem without padding)."""
        stem = self.backbone[0] if isinstance(self.backbone, nn.Sequential) else None
        return isinstance(stem, nn.Conv2d) and stem.padding == (0, 0)

    def _normalised_stem(self, images: Tensor) -> Tensor:
        """stem(x * gain + offset) as one conv of the raw ``x``: the weights scaled by ``gain``,
        the bias shifted by the weights' response to ``offset`` (exact without padding)."""
        stem = self.backbone[0]
        weight = stem.weight * self.gain.view(1, -1, 1, 1)
        bias = stem.bias + (stem.weight * self.offset.view(1, -1, 1, 1)).sum(dim=(1, 2, 3))
        return F.conv2d(images, weight, bias, stride=stem.stride)


class CachedFeatureEncoder(nn.Module):
    """A frozen encoder's cached features (N, F) -> features (N, config.features)."""

    def __init__(self, config: ImageEncoderConfig) -> None:
        super().__init__()
        self.config = config
        width = FEATURE_WIDTH[config.cached]
        self.head = nn.Sequential(
            nn.LayerNorm(width), nn.Linear(width, config.features), nn.GELU()
        )

    def forward(self, features: Tensor) -> Tensor:
        return self.head(features.to(self.head[1].weight.dtype))


class TargetEncoder(nn.Module):
    """The target's boxes and score (N, 9) -> features (N, config.features)."""

    def __init__(self, config: TargetEncoderConfig) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(TARGET_FEATURES + 1, config.hidden),
            nn.GELU(),
            nn.Linear(config.hidden, config.features),
            nn.GELU(),
        )

    def forward(self, target: Tensor) -> Tensor:
        # A zero score is "not detected"; an explicit flag keeps it apart from a tiny score.
        detected = (target[:, SCORE : SCORE + 1] > 0).to(target.dtype)
        return self.mlp(torch.cat([target, detected], dim=1))


def _view_encoder(
    config: ImageEncoderConfig, in_chans: int, scale: Sequence[float]
) -> ImageEncoder | CachedFeatureEncoder:
    if config.cached is not None:
        return CachedFeatureEncoder(config)
    return ImageEncoder(config, in_chans, scale=scale)


def compute_dtype(device: torch.device, default: torch.dtype) -> torch.dtype:
    """The dtype convolutions run in: autocast's on ``device`` if enabled, else ``default``."""
    if torch.is_autocast_enabled(device.type):
        return torch.get_autocast_dtype(device.type)
    return default


def _check(name: str, tensor: Tensor, shape: str, dims: int, uint8: bool) -> None:
    ok_dtype = tensor.dtype == torch.uint8 if uint8 else tensor.is_floating_point()
    if tensor.ndim != dims or not ok_dtype:
        kind = "uint8" if uint8 else "float"
        raise ValueError(
            f"observation '{name}' must be {shape} {kind}, got {tuple(tensor.shape)} {tensor.dtype}"
        )


class ObservationEncoder(nn.Module):
    """The enabled observation parts (flattened over batch and time) -> tokens (N, embed_dim).

    Reads ``rgb`` (N,3,H,W) uint8, ``depth`` (N,1,H,W) float metres, ``target`` (N,9) float and
    ``target_class`` (N,) int64, as far as the config enables them. With ``config.fused`` one
    encoder, ``rgbd``, reads both views; else ``rgb`` and ``depth`` each have their own. A view
    with a ``cached:<encoder>`` backbone is read as its (N,F) features under that key.
    """

    def __init__(self, config: ObservationConfig, embed_dim: int) -> None:
        super().__init__()
        self.config = config
        self.rgbd = self.rgb = self.depth = None
        rgb_scale, depth_scale = (255.0,) * 3, (config.max_depth,)
        if config.fused:
            self.rgbd = ImageEncoder(config.rgb, 4, scale=rgb_scale + depth_scale)
        else:
            if config.rgb is not None:
                self.rgb = _view_encoder(config.rgb, 3, rgb_scale)
            if config.depth is not None:
                self.depth = _view_encoder(config.depth, 1, depth_scale)
        self.target = None if config.target is None else TargetEncoder(config.target)
        parts = (config.rgb, None if config.fused else config.depth, config.target)
        width = sum(part.features for part in parts if part is not None)
        self.project = nn.Linear(width, embed_dim)
        self.target_class = None
        if config.target_class:
            self.target_class = nn.Embedding(len(OBJECT_CLASSES), embed_dim)
            nn.init.normal_(self.target_class.weight, std=0.02)
        self.norm = nn.LayerNorm(embed_dim)

    @property
    def keys(self) -> tuple[str, ...]:
        """The observation keys this encoder reads (``config.keys``)."""
        return self.config.keys

    def forward(self, obs: Mapping[str, Tensor]) -> Tensor:
        config = self.config
        require_keys(obs, config.keys)
        features = []
        for modality, encoder, part in (
            ("rgb", self.rgb, config.rgb),
            ("depth", self.depth, config.depth),
        ):
            if isinstance(encoder, CachedFeatureEncoder):
                _check(part.backbone, obs[part.backbone], "(N,F)", 2, uint8=False)
                features.append(encoder(obs[part.backbone]))
            elif part is not None:
                channels, uint8 = (3, True) if modality == "rgb" else (1, False)
                _check(modality, obs[modality], f"(N,{channels},H,W)", 4, uint8=uint8)
        views = (
            (self.rgbd, (obs.get("rgb"), obs.get("depth"))),
            (self.rgb, (obs.get("rgb"),)),
            (self.depth, (obs.get("depth"),)),
        )
        for encoder, inputs in views:
            if isinstance(encoder, ImageEncoder):
                features.append(encoder(self._stack(inputs, encoder.config.image_size)))
        if self.target is not None:
            _check("target", obs["target"], "(N,9)", 2, uint8=False)
            features.append(self.target(obs["target"].float()))
        tokens = self.project(torch.cat(features, dim=1))
        if self.target_class is not None:
            tokens = tokens + self.target_class(obs["target_class"])
        return self.norm(tokens)

    def _stack(self, views: Sequence[Tensor], size: int) -> Tensor:
        """Raw views (uint8 RGB, depth in metres) stacked on channels, depth clipped in place.

        One cast-copy per pixel, into the compute dtype (autocast's bf16 if on), or float32
        for views that the encoder must resize first; (N, C, H, W), channels-last in memory if
        ``config.channels_last``.
        """
        n, _, height, width = views[0].shape
        dtype = self.project.weight.dtype
        if (height, width) == (size, size):
            dtype = compute_dtype(views[0].device, dtype)
        channels = sum(view.shape[1] for view in views)
        if self.config.channels_last:
            out = views[0].new_empty((n, height, width, channels), dtype=dtype).permute(0, 3, 1, 2)
        else:
            out = views[0].new_empty((n, channels, height, width), dtype=dtype)
        first = 0
        for view in views:
            part = out[:, first : first + view.shape[1]]
            part.copy_(view)
            if view.is_floating_point():  # depth
                part.clamp_(0.0, self.config.max_depth)
            first += view.shape[1]
        return out
