"""Decision Transformer: shapes, config checks, causality, left padding and gradients."""

from __future__ import annotations

import pytest
import torch

from activeview.models import (
    DecisionTransformer,
    DTConfig,
    ImageEncoderConfig,
    ObservationConfig,
    TargetEncoderConfig,
)
from activeview.models.encoders import TARGET_FEATURES
from activeview.world.catalog import OBJECT_CLASSES

K = 5
T = 10
IMAGE = ImageEncoderConfig(channels=(8, 16), image_size=16, features=16)
OBSERVATION = ObservationConfig(
    rgb=IMAGE, depth=IMAGE, target=TargetEncoderConfig(hidden=16, features=16)
)
OBS_KEYS = ("rgb", "depth", "target", "target_class")


def tiny_model(
    n_layer: int = 2, observation: ObservationConfig = OBSERVATION, **config: object
) -> DecisionTransformer:
    """A small DT in eval mode; ``config`` replaces fields of its DTConfig (dropout 0.1)."""
    torch.manual_seed(0)
    sizes = {"context": K, "horizon": T, "n_layer": n_layer, "n_head": 2, "n_embd": 32}
    return DecisionTransformer(DTConfig(**{**sizes, "dropout": 0.1, **config}), observation).eval()


def windows(batch: int = 3, steps: int = K, seed: int = 0, first: int = 2) -> dict:
    """Random windows of ``steps`` real steps starting at timestep ``first``."""
    generator = torch.Generator().manual_seed(seed)

    def uniform(*shape: int) -> torch.Tensor:
        return torch.rand(batch, steps, *shape, generator=generator)

    target = uniform(TARGET_FEATURES)
    target[:, ::2] = 0.0  # not detected at every other step
    target_class = torch.randint(0, len(OBJECT_CLASSES), (batch, 1), generator=generator)
    return {
        "rgb": torch.randint(
            0, 256, (batch, steps, 3, 8, 10), dtype=torch.uint8, generator=generator
        ),
        "depth": 12.0 * uniform(1, 8, 10),
        "target": target,
        "target_class": target_class.expand(batch, steps).clone(),
        "rtg": T * uniform(),
        "timestep": (first + torch.arange(steps)).expand(batch, steps).clone(),
        "action": torch.randint(0, 7, (batch, steps), generator=generator),
    }


def changed(batch: dict, key: str, step: int, seed: int = 1) -> dict:
    """A copy of ``batch`` with ``key`` at ``step`` replaced by other (valid) values."""
    other = windows(len(batch["rtg"]), batch["rtg"].shape[1], seed=seed)[key]
    value = batch[key].clone()
    value[:, step] = other[:, step]
    return dict(batch, **{key: value})


def test_logits_have_one_row_per_step() -> None:
    model = tiny_model()
    batch = windows()
    logits = model(batch)
    assert logits.shape == (3, K, 7)
    assert logits.dtype == torch.float32
    masked = model(dict(batch, mask=torch.ones(3, K, dtype=torch.bool)))
    torch.testing.assert_close(masked, logits)


def test_fewer_steps_than_context_are_fine_more_are_refused() -> None:
    model = tiny_model()
    assert model(windows(steps=2)).shape == (3, 2, 7)
    with pytest.raises(ValueError, match="context"):
        model(windows(steps=K + 1))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"context": 11, "horizon": 10}, "context K=11 is larger than the horizon T=10"),
        ({"n_embd": 30, "n_head": 4}, "not divisible"),
        ({"context": 0}, "context"),
        ({"horizon": 0}, "horizon"),
        ({"dropout": 1.0}, "dropout"),
        ({"attention_dropout": -0.1}, "model.dt.attention_dropout=-0.1"),
    ],
)
def test_bad_dt_config_is_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        DTConfig(**kwargs)


def test_missing_key_is_named() -> None:
    model = tiny_model()
    for key in ("rtg", "timestep", "action", *OBS_KEYS):
        batch = windows()
        del batch[key]
        with pytest.raises(KeyError, match=f"'{key}'"):
            model(batch)


def test_bad_mask_is_refused() -> None:
    model = tiny_model()
    with pytest.raises(ValueError, match="'mask' must be"):
        model(dict(windows(), mask=torch.ones(3, K, dtype=torch.int64)))


@pytest.mark.parametrize("key", ["rtg", "action", *OBS_KEYS])
def test_later_steps_do_not_change_earlier_logits(key: str) -> None:
    model = tiny_model()
    batch = windows()
    step = 3  # a step where the target is detected in both batches
    before, after = model(batch), model(changed(batch, key, step))
    torch.testing.assert_close(after[:, :step], before[:, :step])
    if key == "action":  # a_t is what is predicted at t: it only informs later steps
        torch.testing.assert_close(after[:, step], before[:, step])
        assert not torch.allclose(after[:, step + 1 :], before[:, step + 1 :])
    else:
        assert not torch.allclose(after[:, step], before[:, step])


def test_without_action_tokens_the_context_actions_change_nothing() -> None:
    model = tiny_model(action_tokens=False)
    batch = windows()
    other = windows(seed=1)["action"]
    torch.testing.assert_close(model(dict(batch, action=other)), model(batch))
    assert not torch.allclose(model(changed(batch, "rtg", 1)), model(batch))


def test_left_padding_is_ignored() -> None:
    model = tiny_model()
    real = 3
    short = windows(steps=real, first=4)
    padded = windows(steps=K, seed=7)  # garbage everywhere in the padded prefix
    for key, value in short.items():
        padded[key][:, K - real :] = value
    padded["mask"] = torch.arange(K).expand(3, K) >= K - real
    expected = model(short)
    torch.testing.assert_close(model(padded)[:, K - real :], expected)
    zeroed = {key: value.clone() for key, value in padded.items()}
    for key in (*OBS_KEYS, "rtg", "timestep", "action"):
        zeroed[key][:, : K - real] = 0
    torch.testing.assert_close(model(zeroed)[:, K - real :], expected)


def test_padded_observations_are_not_encoded() -> None:
    model = tiny_model()
    seen = []
    model.observation.register_forward_pre_hook(lambda _, args: seen.append(len(args[0]["rgb"])))
    mask = torch.tensor([[False, False, True, True, True], [True] * K, [False] * 4 + [True]])
    model(dict(windows(), mask=mask))
    assert seen == [int(mask.sum())]


def test_dropout_only_in_training() -> None:
    model = tiny_model()
    batch = windows()
    torch.testing.assert_close(model(batch), model(batch))
    model.train()
    torch.manual_seed(0)
    first = model(batch)
    assert not torch.allclose(first, model(batch))


def test_attention_dropout_has_its_own_rate_and_defaults_to_dropout() -> None:
    assert DTConfig(dropout=0.2).attention_rate == 0.2
    assert DTConfig(dropout=0.2, attention_dropout=0.0).attention_rate == 0.0
    batch = windows()
    for attention, random in ((0.5, True), (0.0, False)):
        model = tiny_model(dropout=0.0, attention_dropout=attention).train()
        assert torch.allclose(model(batch), model(batch)) is not random


def test_gradient_reaches_every_parameter() -> None:
    model = tiny_model().train()
    batch = windows(batch=4, seed=3)
    batch["action"] = torch.arange(4 * K).view(4, K) % 7  # every action embedding row is used
    batch["target_class"] = torch.arange(4)[:, None].expand(4, K).clone()
    batch["mask"] = torch.tensor([[False] + [True] * (K - 1)] + [[True] * K] * 3)
    logits = model(batch)
    torch.nn.functional.cross_entropy(logits.flatten(0, 1), batch["action"].flatten()).backward()
    for name, param in model.named_parameters():
        assert param.grad is not None and param.grad.abs().sum() > 0, name


def pruned_twin(**config: object) -> tuple[DecisionTransformer, DecisionTransformer]:
    """The same weights twice (dropout 0): the last block full, and computed at the
    observation tokens alone."""
    full = tiny_model(dropout=0.0, **config)
    pruned = tiny_model(dropout=0.0, prune_last_block=True, **config)
    pruned.load_state_dict(full.state_dict())
    return full, pruned


def test_pruned_last_block_is_the_same_function() -> None:
    full, pruned = pruned_twin()
    batch = windows()
    torch.testing.assert_close(pruned(batch), full(batch))
    torch.testing.assert_close(pruned(batch, last_only=True), full(batch)[:, -1:])
    padded = dict(batch, mask=torch.arange(K).expand(3, K) >= 2)
    torch.testing.assert_close(pruned(padded), full(padded))
    torch.testing.assert_close(pruned(padded, last_only=True), full(padded)[:, -1:])
    assert full(batch, last_only=True).shape == (3, 1, 7)


def test_pruned_last_block_has_the_same_gradients() -> None:
    full, pruned = pruned_twin(n_layer=3)
    batch = dict(windows(batch=4, seed=3), mask=torch.arange(K).expand(4, K) >= 1)
    for model in (full, pruned):
        logits = model.train()(batch)[batch["mask"]]
        torch.nn.functional.cross_entropy(logits, batch["action"][batch["mask"]]).backward()
    grads = {name: param.grad for name, param in pruned.named_parameters()}
    for name, param in full.named_parameters():
        torch.testing.assert_close(grads[name], param.grad, msg=name)


@pytest.mark.parametrize("action_tokens", [True, False])
def test_decoding_step_by_step_gives_the_forward_logits(action_tokens: bool) -> None:
    model = tiny_model(n_layer=3, context=K, action_tokens=action_tokens)
    batch = windows(first=0)
    with torch.no_grad():
        batch["observation"] = model.encode({key: batch.pop(key).flatten(0, 1) for key in OBS_KEYS})
    batch["observation"] = batch["observation"].view(3, K, -1)
    cache = model.new_cache()
    for t in range(K):
        step = {key: batch[key][:, t] for key in ("observation", "rtg")}
        if t > 0:
            step["action"] = batch["action"][:, t - 1]
        window = {key: value[:, : t + 1] for key, value in batch.items()}
        torch.testing.assert_close(model.decode(step, t, cache), model(window)[:, -1])
    assert cache[0].length == 3 * K - 1
    with pytest.raises(ValueError, match="decode runs steps 0..4"):
        model.decode(step, K, cache)
    with pytest.raises(ValueError, match="decode steps in order from a new_cache"):
        model.decode(step, 2, model.new_cache())


def test_encoders_can_be_turned_off() -> None:
    only_target = ObservationConfig(rgb=None, depth=None, target_class=False)
    model = tiny_model(n_layer=1, observation=only_target)
    batch = {key: value for key, value in windows().items() if key not in ("rgb", "depth")}
    assert model(batch).shape == (3, K, 7)


def test_param_groups_split_every_parameter_once() -> None:
    model = tiny_model()
    decay, no_decay = model.configure_param_groups(weight_decay=0.1)
    assert decay["weight_decay"] == 0.1 and no_decay["weight_decay"] == 0.0
    ids = [id(p) for group in (decay, no_decay) for p in group["params"]]
    assert sorted(ids) == sorted(id(p) for p in model.parameters())
    no_decay_ids = {id(p) for p in no_decay["params"]}
    assert id(model.embed_action.weight) in no_decay_ids
    assert id(model.blocks[0].ln_1.weight) in no_decay_ids
    assert id(model.head.bias) in no_decay_ids
    assert id(model.head.weight) not in no_decay_ids


def test_encoded_observations_give_the_same_logits() -> None:
    model, batch = tiny_model(), windows()
    flat = {key: batch[key].flatten(0, 1) for key in OBS_KEYS}
    encoded = {key: batch[key] for key in ("rtg", "timestep", "action")}
    encoded["observation"] = model.encode(flat).view(3, K, -1)
    with torch.no_grad():
        torch.testing.assert_close(model(encoded), model(batch))
