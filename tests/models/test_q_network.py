"""The Markov baselines' network: shapes, the timestep input, input and config checks."""

import pytest
import torch

from activeview.models import ImageEncoderConfig, ObservationConfig, TargetEncoderConfig
from activeview.models.q_network import QNetwork, QNetworkConfig
from activeview.world.catalog import N_ACTIONS, OBJECT_CLASSES

TINY_IMAGE = ImageEncoderConfig(channels=(8, 16), image_size=16, features=16)
OBSERVATION = ObservationConfig(
    rgb=TINY_IMAGE, depth=TINY_IMAGE, target=TargetEncoderConfig(hidden=16, features=16)
)
CONFIG = QNetworkConfig(embed_dim=32, hidden=(32, 16), horizon=10)


def observations(n: int, timestep: int | None = 0) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    obs = {
        "rgb": torch.randint(0, 256, (n, 3, 8, 10), dtype=torch.uint8, generator=generator),
        "depth": 12.0 * torch.rand(n, 1, 8, 10, generator=generator),
        "target": torch.rand(n, 9, generator=generator),
        "target_class": torch.randint(0, len(OBJECT_CLASSES), (n,), generator=generator),
    }
    if timestep is not None:
        obs["timestep"] = torch.full((n,), timestep, dtype=torch.int64)
    return obs


def test_one_output_per_action_and_observation():
    network = QNetwork(CONFIG, OBSERVATION)
    assert network(observations(6)).shape == (6, N_ACTIONS)
    assert network.keys == ("rgb", "depth", "target", "target_class", "timestep")
    assert QNetwork(CONFIG, OBSERVATION, n_actions=3)(observations(2)).shape == (2, 3)


def test_the_step_changes_the_values_unless_switched_off():
    torch.manual_seed(0)
    network = QNetwork(CONFIG, OBSERVATION).eval()
    assert not torch.allclose(network(observations(4, 0)), network(observations(4, 9)))
    blind = QNetwork(QNetworkConfig(embed_dim=32, hidden=(32,), timestep=False), OBSERVATION)
    assert "timestep" not in blind.keys
    assert blind(observations(4, None)).shape == (4, N_ACTIONS)


def test_outputs_of_an_observation_do_not_depend_on_the_rest_of_the_batch():
    network = QNetwork(CONFIG, OBSERVATION).eval()
    obs = observations(5)
    alone = network({key: value[:1] for key, value in obs.items()})
    assert torch.allclose(network(obs)[:1], alone, atol=1e-6)


def test_gradients_reach_the_observation_encoder():
    network = QNetwork(CONFIG, OBSERVATION)
    network(observations(3)).sum().backward()
    assert network.observation.rgbd.backbone[0].weight.grad.abs().sum() > 0
    assert network.embed_timestep.weight.grad.abs().sum() > 0


def test_bad_inputs_name_the_key():
    network = QNetwork(CONFIG, OBSERVATION)
    with pytest.raises(KeyError, match="timestep"):
        network(observations(2, None))
    obs = observations(2) | {"timestep": torch.zeros(2, 1, dtype=torch.int64)}
    with pytest.raises(ValueError, match="'timestep' must be"):
        network(obs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"hidden": ()}, "hidden"), ({"embed_dim": 0}, "embed_dim"), ({"horizon": 0}, "horizon")],
)
def test_bad_configs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        QNetworkConfig(**kwargs)
