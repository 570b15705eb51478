"""Observation encoders: every toggle combination, input checks, timm backbones and weights."""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest
import torch

from activeview.models import (
    ImageEncoderConfig,
    ObservationConfig,
    ObservationEncoder,
    TargetEncoderConfig,
)
from activeview.models.encoders import TARGET_FEATURES
from activeview.world.catalog import OBJECT_CLASSES

EMBED = 32
TINY_IMAGE = ImageEncoderConfig(channels=(8, 16), image_size=16, features=16)
TINY_TARGET = TargetEncoderConfig(hidden=16, features=16)
TIMM_NAME = "mobilenetv3_small_050"


def tiny_observation(
    rgb: bool = True, depth: bool = True, target: bool = True, target_class: bool = True
) -> ObservationConfig:
    return ObservationConfig(
        rgb=TINY_IMAGE if rgb else None,
        depth=TINY_IMAGE if depth else None,
        target=TINY_TARGET if target else None,
        target_class=target_class,
    )


def observations(n: int, seed: int = 0, hw: tuple[int, int] = (8, 10)) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    target = torch.rand(n, TARGET_FEATURES, generator=generator)
    target[: n // 2] = 0.0  # not detected
    return {
        "rgb": torch.randint(0, 256, (n, 3, *hw), dtype=torch.uint8, generator=generator),
        "depth": 12.0 * torch.rand(n, 1, *hw, generator=generator),
        "target": target,
        "target_class": torch.randint(0, len(OBJECT_CLASSES), (n,), generator=generator),
    }


TOGGLES = [t for t in itertools.product((True, False), repeat=4) if any(t[:3])]


@pytest.mark.parametrize(("rgb", "depth", "target", "target_class"), TOGGLES)
def test_every_encoder_combination_gives_one_token_per_observation(
    rgb: bool, depth: bool, target: bool, target_class: bool
) -> None:
    config = tiny_observation(rgb, depth, target, target_class)
    torch.manual_seed(0)
    tokens = ObservationEncoder(config, EMBED)(observations(6))
    assert tokens.shape == (6, EMBED)
    assert torch.isfinite(tokens).all()


def test_keys_and_name_list_the_enabled_parts_in_order() -> None:
    assert tiny_observation().keys == ("rgb", "depth", "target", "target_class")
    assert tiny_observation().name == "rgb+depth+target+class"
    only_depth = tiny_observation(rgb=False, target=False, target_class=False)
    assert only_depth.keys == ("depth",)
    assert only_depth.name == "depth"
    assert tiny_observation(depth=False).name == "rgb+target+class"
    assert ObservationEncoder(only_depth, EMBED).keys == ("depth",)


def test_default_observation_config_enables_everything() -> None:
    config = ObservationConfig()
    assert config.keys == ("rgb", "depth", "target", "target_class")
    assert config.rgb == ImageEncoderConfig()


def test_no_encoder_enabled_is_refused() -> None:
    with pytest.raises(ValueError, match="no observation encoder enabled"):
        ObservationConfig(rgb=None, depth=None, target=None)


@pytest.mark.parametrize("key", ["rgb", "depth", "target", "target_class"])
def test_missing_key_is_named(key: str) -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(tiny_observation(), EMBED)
    obs = observations(4)
    del obs[key]
    with pytest.raises(KeyError, match=f"'{key}'"):
        encoder(obs)


def test_wrong_dtype_is_refused() -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(tiny_observation(), EMBED)
    obs = observations(4)
    obs["rgb"] = obs["rgb"].float()
    with pytest.raises(ValueError, match="'rgb' must be"):
        encoder(obs)


def test_views_of_any_size_are_resized() -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(tiny_observation(), EMBED)
    assert encoder(observations(3, hw=(8, 10))).shape == (3, EMBED)
    assert encoder(observations(3, hw=(96, 96))).shape == (3, EMBED)


def test_depth_beyond_max_depth_reads_as_max_depth() -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(tiny_observation(), EMBED).eval()
    obs = observations(4)
    far = dict(obs, depth=obs["depth"].clamp(max=10.0))
    torch.testing.assert_close(encoder(obs), encoder(far))


def test_config_lists_become_tuples_and_configs_are_hashable() -> None:
    config = ImageEncoderConfig(channels=[8, 16], image_size=16)  # type: ignore[arg-type]
    assert config.channels == (8, 16)
    assert hash(tiny_observation()) == hash(tiny_observation())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"image_size": 8}, "image_size"),
        ({"channels": ()}, "channels"),
        ({"channels": (8, 0)}, "channels"),
        ({"features": 0}, "features"),
        ({"stem_stride": 0}, "stem_stride"),
        ({"stem_stride": 32, "image_size": 16}, "shrink a 16 px view to nothing"),
        ({"backbone": "no_such_net"}, "timm.list_models"),
        ({"pretrained": True}, "timm backbones only"),
        ({"weights": "cnn.pt"}, "timm backbones only"),
    ],
)
def test_bad_image_config_is_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ImageEncoderConfig(**kwargs)


@pytest.mark.parametrize(("stem_stride", "kernel", "first_map"), [(2, 3, 8), (4, 4, 4), (1, 3, 16)])
def test_the_stem_stride_sets_the_first_block(
    stem_stride: int, kernel: int, first_map: int
) -> None:
    config = ImageEncoderConfig(
        channels=(8, 16), image_size=16, features=16, stem_stride=stem_stride
    )
    encoder = ObservationEncoder(ObservationConfig(rgb=config, depth=None, target=None), EMBED)
    stem = encoder.rgb.backbone[0]
    assert (stem.kernel_size, stem.stride) == ((kernel, kernel), (stem_stride, stem_stride))
    assert config.cnn_output_size() == (first_map + 1) // 2
    assert encoder(observations(2, hw=(16, 16))).shape == (2, EMBED)


@pytest.mark.parametrize("fuse_rgbd", [False, True])
def test_a_padding_free_stem_reads_raw_views_with_the_same_function_and_gradients(
    fuse_rgbd: bool,
) -> None:
    torch.manual_seed(0)
    patch = ImageEncoderConfig(channels=(8, 16), image_size=16, features=16, stem_stride=4)
    config = ObservationConfig(rgb=patch, depth=patch, target=None, fuse_rgbd=fuse_rgbd)
    encoder = ObservationEncoder(config, EMBED)
    image = encoder.rgbd if fuse_rgbd else encoder.rgb
    assert image.folds_normalisation
    obs = observations(3, hw=(16, 16))
    views = encoder._stack([obs["rgb"], obs["depth"]] if fuse_rgbd else [obs["rgb"]], 16)

    def explicit() -> torch.Tensor:  # normalise the pixels, then the stem as a plain conv
        return image.head(image.backbone(torch.addcmul(image.offset, views, image.gain)))

    folded = image(views)
    torch.testing.assert_close(folded, explicit(), rtol=1e-5, atol=1e-5)
    stem = image.backbone[0].weight
    (grad_folded,) = torch.autograd.grad(folded.sum(), stem)
    (grad_explicit,) = torch.autograd.grad(explicit().sum(), stem)
    torch.testing.assert_close(grad_folded, grad_explicit, rtol=1e-4, atol=1e-5)
    padded = ObservationEncoder(tiny_observation(), EMBED).rgb  # 3x3 stride-2 stem, padding 1
    assert not padded.folds_normalisation


@pytest.mark.parametrize(("stem_stride", "fuse_rgbd"), [(2, False), (4, True)])
def test_channels_last_views_give_the_nchw_function_and_gradients(
    stem_stride: int, fuse_rgbd: bool
) -> None:
    image = ImageEncoderConfig(
        channels=(8, 16), image_size=16, features=16, stem_stride=stem_stride
    )
    obs = observations(3, hw=(16, 16))
    outputs, grads = [], []
    for channels_last in (True, False):
        torch.manual_seed(0)
        config = ObservationConfig(
            rgb=image, depth=image, fuse_rgbd=fuse_rgbd, channels_last=channels_last
        )
        encoder = ObservationEncoder(config, EMBED)
        views = encoder._stack([obs["rgb"], obs["depth"]], 16)
        assert views.shape == (3, 4, 16, 16)
        assert views.is_contiguous(memory_format=torch.channels_last) == channels_last
        tokens = encoder(obs)
        outputs.append(tokens)
        grads.append(torch.autograd.grad(tokens.square().sum(), list(encoder.parameters())))
    torch.testing.assert_close(outputs[0], outputs[1], rtol=1e-5, atol=1e-5)
    for last, first in zip(*grads, strict=True):
        torch.testing.assert_close(last, first, rtol=1e-3, atol=1e-4)


def test_fused_rgbd_is_one_encoder_that_sees_both_views() -> None:
    torch.manual_seed(0)
    fused = ObservationEncoder(replace(tiny_observation(), fuse_rgbd=True), EMBED).eval()
    assert fused.rgb is None and fused.depth is None
    assert fused.rgbd.backbone[0].in_channels == 4
    obs = observations(4)
    for key in ("rgb", "depth"):
        changed = dict(obs, **{key: obs[key].flip(0)})
        assert not torch.allclose(fused(obs), fused(changed)), key
    separate = ObservationEncoder(tiny_observation(), EMBED)  # the default: one per view
    assert separate.rgbd is None
    assert (separate.rgb.backbone[0].in_channels, separate.depth.backbone[0].in_channels) == (3, 1)
    # Fusion halves the image encoders' parameters: one backbone and head instead of two.
    count = lambda module: sum(p.numel() for p in module.parameters())  # noqa: E731
    assert count(fused.rgbd) < count(separate.rgb) + count(separate.depth)


@pytest.mark.parametrize("hw", [(16, 16), (24, 20)])
@pytest.mark.parametrize("fuse_rgbd", [False, True])
def test_bf16_autocast_gives_the_float32_tokens_closely(
    hw: tuple[int, int], fuse_rgbd: bool
) -> None:
    # (24, 20) views are resized first, which CPU kernels do in float32 only.
    torch.manual_seed(0)
    encoder = ObservationEncoder(replace(tiny_observation(), fuse_rgbd=fuse_rgbd), EMBED).eval()
    obs = observations(4, hw=hw)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        low = encoder(obs)
    full = encoder(obs)
    assert full.dtype == torch.float32
    torch.testing.assert_close(low.float(), full, atol=0.1, rtol=0.05)
    assert not torch.allclose(full, encoder(observations(4, seed=1, hw=hw)), atol=0.1)


def test_fusion_needs_both_views() -> None:
    only_rgb = replace(tiny_observation(depth=False), fuse_rgbd=True)
    encoder = ObservationEncoder(only_rgb, EMBED)
    assert not only_rgb.fused and encoder.rgbd is None and encoder.rgb is not None


def test_gradient_reaches_every_encoder_parameter() -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(tiny_observation(), EMBED)
    obs = observations(8)
    obs["target_class"] = torch.arange(8) % len(OBJECT_CLASSES)
    encoder(obs).square().sum().backward()
    for name, param in encoder.named_parameters():
        assert param.grad is not None and param.grad.abs().sum() > 0, name


def timm_observation(**image: object) -> ObservationConfig:
    config = ImageEncoderConfig(backbone=TIMM_NAME, image_size=32, features=16, **image)
    return ObservationConfig(rgb=config, depth=config, target=None, target_class=False)


def test_timm_backbone_runs_on_rgb_and_depth() -> None:
    torch.manual_seed(0)
    encoder = ObservationEncoder(timm_observation(), EMBED).eval()
    assert encoder.rgb.backbone.conv_stem.in_channels == 3
    assert encoder.depth.backbone.conv_stem.in_channels == 1
    assert encoder(observations(2)).shape == (2, EMBED)


def test_timm_weights_are_loaded_from_a_local_file(tmp_path) -> None:
    import timm

    torch.manual_seed(1)
    source = timm.create_model(TIMM_NAME, pretrained=False)  # with classifier, 3 channels
    path = tmp_path / "backbone.pth"
    torch.save(source.state_dict(), path)
    encoder = ObservationEncoder(timm_observation(weights=str(path)), EMBED)
    rgb, depth = encoder.rgb.backbone, encoder.depth.backbone
    torch.testing.assert_close(rgb.blocks[0][0].conv_dw.weight, source.blocks[0][0].conv_dw.weight)
    stem = source.conv_stem.weight
    torch.testing.assert_close(depth.conv_stem.weight, stem.sum(dim=1, keepdim=True))


def test_missing_weights_file_is_named(tmp_path) -> None:
    path = tmp_path / "missing.pth"
    with pytest.raises(ValueError, match="does not exist"):
        ObservationEncoder(timm_observation(weights=str(path)), EMBED)


def test_incompatible_weights_are_refused(tmp_path) -> None:
    path = tmp_path / "other.pth"
    torch.save({"conv_stem.weight": torch.zeros(3, 3, 3, 3)}, path)
    with pytest.raises(ValueError, match="do not fit"):
        ObservationEncoder(timm_observation(weights=str(path)), EMBED)


def test_pretrained_without_cached_weights_asks_for_a_local_file(tmp_path, monkeypatch) -> None:
    import huggingface_hub.constants

    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path / "hf"))
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "torch"))
    with pytest.raises(ValueError, match="weights: <local path>"):
        ObservationEncoder(timm_observation(pretrained=True), EMBED)


def test_target_encoder_reads_the_env_target_layout() -> None:
    from activeview.envs.batched import TARGET_FIELDS
    from activeview.models.encoders import SCORE

    assert len(TARGET_FIELDS) == TARGET_FEATURES and TARGET_FIELDS[SCORE] == "score"
