"""The Markov baselines: transition and episode batches, the policy wrapper, target networks,
the experiment configs' parity with the DT's, and a seconds-long `activeview fit` of each."""

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from mlflow import MlflowClient

from activeview.algorithms.cql import cql_regularizer
from activeview.algorithms.dqn import DQNModule
from activeview.algorithms.markov import MarkovModule
from activeview.algorithms.sac import SACModule
from activeview.cli.fit import fit
from activeview.data.storage import read_manifest
from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.models import ImageEncoderConfig, ObservationConfig, TargetEncoderConfig
from activeview.models.decision_transformer import DTConfig
from activeview.models.q_network import QNetwork, QNetworkConfig
from activeview.policies.decision_transformer import observation_tensors
from activeview.policies.markov import MarkovPolicy
from activeview.tracking import TrackingConfig, find_runs, resolve_tracking_uri
from activeview.training.checkpoints import load_module
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.windows import gather_episodes, gather_transitions

KEYS = ("rgb", "depth", "target", "target_class")
T = 10
TINY_IMAGE = ImageEncoderConfig(channels=(8, 16), image_size=16, features=16)
TINY_OBSERVATION = ObservationConfig(
    rgb=TINY_IMAGE, depth=TINY_IMAGE, target=TargetEncoderConfig(hidden=16, features=16)
)
TINY_NETWORK = QNetworkConfig(embed_dim=32, hidden=(32,))
EXPERIMENTS = Path("configs/experiment")
# Each Markov baseline and the DT config whose data and interaction budget it must share.
MATCHING_DT = {
    "reinforce": "dt_online_random",
    "dqn": "dt_online_random",
    "sac": "dt_online_random",
    "cql_dqn_offline": "dt_offline",
    "cql_sac_offline": "dt_offline",
    "cql_dqn_online": "dt_online_expert",
    "cql_sac_online": "dt_online_expert",
}


def load_config(name: str) -> dict:
    return yaml.safe_load((EXPERIMENTS / f"{name}.yaml").read_text())


# --- batches ----------------------------------------------------------------------------------


def test_a_transition_is_the_step_from_its_pose_to_the_next(scene_bank, trajectories):
    traj = np.array([0, 3, 3, 7])
    step = np.array([0, 4, T - 1, T - 1])
    batch = gather_transitions(scene_bank, trajectories, traj, step, KEYS, max_depth=5.0)
    for i, (n, t) in enumerate(zip(traj, step, strict=True)):
        slot = trajectories.slot[n]
        for prefix, pose in (("", trajectories.pose[n, t]), ("next_", trajectories.pose[n, t + 1])):
            assert np.array_equal(
                batch[prefix + "rgb"][i].numpy(), scene_bank.rgb[pose].transpose(2, 0, 1)
            )
            depth = np.clip(scene_bank.depth[pose].astype(np.float32), 0, 5.0)
            assert np.array_equal(batch[prefix + "depth"][i, 0].numpy(), depth)
            target = np.concatenate(
                [
                    scene_bank.target_box[pose, slot],
                    [scene_bank.reward[pose, slot]],
                    scene_bank.gt_box[pose, slot],  # the target's visible box
                ]
            )
            assert np.allclose(batch[prefix + "target"][i].numpy(), target)
            assert batch[prefix + "target_class"][i] == scene_bank.target_class(pose, slot)
        assert batch["action"][i] == trajectories.action[n, t]
        assert batch["reward"][i] == trajectories.reward[n, t]
    assert batch["done"].tolist() == [False, False, True, True]
    assert batch["timestep"].tolist() == step.tolist()
    assert batch["next_timestep"].tolist() == [1, 5, T - 1, T - 1]  # capped: never bootstrapped
    assert batch["action"].dtype == torch.int64 and batch["done"].dtype == torch.bool


def test_only_the_keys_asked_for_are_gathered(scene_bank, trajectories):
    batch = gather_transitions(
        scene_bank, trajectories, np.array([1]), np.array([2]), ["target"], 5.0
    )
    steps = {"timestep", "next_timestep", "action", "reward", "done"}
    assert set(batch) == {"target", "next_target"} | steps
    with pytest.raises(ValueError, match=r"\[0, 10\)"):
        gather_transitions(scene_bank, trajectories, np.array([1]), np.array([T]), ["target"], 5.0)


def test_an_episode_batch_is_whole_trajectories_with_their_rewards(scene_bank, trajectories):
    traj = np.array([2, 5, 5])
    batch = gather_episodes(scene_bank, trajectories, traj, KEYS, max_depth=5.0)
    assert batch["rgb"].shape[:2] == (3, T) and bool(batch["mask"].all())
    assert np.array_equal(batch["reward"].numpy(), trajectories.reward[traj])
    assert np.array_equal(batch["action"].numpy(), trajectories.action[traj])
    assert batch["timestep"][0].tolist() == list(range(T))


def test_an_unknown_batch_kind_names_the_key():
    with pytest.raises(ValueError, match="data.batch_kind"):
        TrajectoryDataModule(batch_kind="steps")


# --- the policy wrapper -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def network() -> QNetwork:
    torch.manual_seed(0)
    return QNetwork(TINY_NETWORK, TINY_OBSERVATION).eval()


def reset_env(scene_bank, n: int = 12):
    env = BatchedEnv(scene_bank, horizon=T, max_depth=TINY_OBSERVATION.max_depth)
    ids = select_episodes(scene_bank, split="test")[:n]
    obs, info = env.reset(ids)
    return env, obs, info


def test_the_greedy_action_is_the_argmax_of_q(scene_bank, network):
    env, obs, info = reset_env(scene_bank)
    policy = MarkovPolicy(network)
    policy.reset(scene_bank, info["pose"], info["slot"], T, seed=0)
    target_class = torch.from_numpy(scene_bank.target_class(info["pose"], info["slot"]))
    for t in range(3):
        step = observation_tensors(obs, target_class.long(), TINY_OBSERVATION.keys)
        step["timestep"] = torch.full((len(info["pose"]),), t)
        with torch.no_grad():
            expected = network(step).argmax(dim=1).numpy()
        action = policy.act(obs, info, t)
        assert np.array_equal(action, expected)
        obs, _, _, _, info = env.step(action)


def test_sampling_and_epsilon_are_seeded_and_explore(scene_bank, network):
    _, obs, info = reset_env(scene_bank, n=40)

    def actions(policy, seed):
        policy.reset(scene_bank, info["pose"], info["slot"], T, seed=seed)
        return policy.act(obs, info, 0)

    greedy = actions(MarkovPolicy(network), 0)
    for policy in (MarkovPolicy(network, temperature=1.0), MarkovPolicy(network, epsilon=1.0)):
        assert np.array_equal(actions(policy, 3), actions(policy, 3))
        assert not np.array_equal(actions(policy, 3), greedy)
    assert np.array_equal(actions(MarkovPolicy(network, epsilon=0.0), 1), greedy)


def test_the_policy_refuses_a_longer_horizon_and_bad_knobs(scene_bank, network):
    _, _, info = reset_env(scene_bank)
    with pytest.raises(ValueError, match="horizon"):
        MarkovPolicy(network).reset(scene_bank, info["pose"], info["slot"], T + 1, seed=0)
    with pytest.raises(ValueError, match="epsilon"):
        MarkovPolicy(network, epsilon=1.5)
    with pytest.raises(ValueError, match="temperature"):
        MarkovPolicy(network, temperature=-1.0)


# --- modules ----------------------------------------------------------------------------------


def flat(network: QNetwork) -> torch.Tensor:
    return torch.nn.utils.parameters_to_vector(network.parameters()).detach().clone()


@pytest.mark.parametrize("shared_encoder", [False, True])
@pytest.mark.parametrize("every", [1, 2])
def test_targets_move_by_polyak_averaging_every_n_updates(every, shared_encoder):
    module = SACModule(
        TINY_NETWORK,
        TINY_OBSERVATION,
        tau=0.25,
        target_update_every=every,
        shared_encoder=shared_encoder,
    )
    pairs = module.target_pairs()
    assert all(torch.equal(flat(target), flat(online)) for target, online in pairs)
    assert not any(p.requires_grad for target, _ in pairs for p in target.parameters())
    for update in (1, 2):
        before = [flat(target) for target, _ in pairs]
        with torch.no_grad():  # as if the optimiser had stepped the online critics
            for _, online in pairs:
                for param in online.parameters():
                    param.add_(torch.randn_like(param))
        module.on_train_batch_end(None, None, update - 1)
        for (target, online), prior in zip(pairs, before, strict=True):
            moved = 0.75 * prior + 0.25 * flat(online)
            expected = moved if update % every == 0 else prior
            assert torch.allclose(flat(target), expected, atol=1e-6)
    assert int(module.updates) == 2


def manual_optimisation(module: SACModule) -> list[torch.optim.Optimizer]:
    """What Lightning's manual optimisation gives a module outside a trainer."""
    optimizers = module.configure_optimizers()
    module.optimizers = lambda use_pl_optimizer=True: optimizers
    module.manual_backward = lambda loss, *args, **kwargs: loss.backward()
    module.log_step_metrics = lambda *args, **kwargs: None
    return optimizers


def ids(parameters) -> list[int]:
    return [id(p) for p in parameters]


@pytest.mark.parametrize(("shared_encoder", "passes"), [(False, 6), (True, 3)])
def test_a_shared_encoder_encodes_once_and_learns_from_the_critics_only(
    scene_bank, trajectories, shared_encoder, passes
):
    batch = gather_transitions(
        scene_bank, trajectories, np.arange(8), np.arange(8) % T, KEYS, max_depth=10.0
    )
    torch.manual_seed(0)
    module = SACModule(TINY_NETWORK, TINY_OBSERVATION, shared_encoder=shared_encoder)
    networks = (module.model, module.q1, module.q2, module.q1_target, module.q2_target)
    encoders = list({id(n.observation): n.observation for n in networks}.values())
    assert len(encoders) == (2 if shared_encoder else 5)
    actor, critics, _ = manual_optimisation(module)
    actor_params = ids(p for group in actor.param_groups for p in group["params"])
    critic_params = ids(p for group in critics.param_groups for p in group["params"])
    assert len(critic_params) == len(set(critic_params))
    assert set(ids(module.q1.observation.parameters())) <= set(critic_params)
    actor_encoder = set(ids(module.model.observation.parameters()))
    assert bool(actor_encoder & set(actor_params)) is not shared_encoder
    forward, backward = [], []
    for network in encoders:
        network.register_forward_hook(lambda *args: forward.append(1))
        network.register_full_backward_hook(lambda *args: backward.append(1))
    before = flat(module.q1.observation)
    module.training_step(batch, 0)
    assert len(forward) == passes
    assert len(backward) == passes // 2  # critics and actor, or the critics' loss only
    assert not torch.equal(flat(module.q1.observation), before)


def test_dqn_explores_epsilon_greedily_only_when_asked():
    module = DQNModule(TINY_NETWORK, TINY_OBSERVATION, epsilon_start=0.8, exploration_epochs=10)
    assert module.policy().epsilon == 0.0 and module.policy().temperature == 0.0
    assert module.policy(1.0).epsilon == pytest.approx(0.8)  # epoch 0
    fixed = DQNModule(TINY_NETWORK, TINY_OBSERVATION, epsilon_end=0.1, exploration_epochs=0)
    assert fixed.policy(1.0).epsilon == pytest.approx(0.1)


def test_the_dqn_loss_adds_the_cql_penalty_at_its_online_weight_online(scene_bank, trajectories):
    batch = gather_transitions(
        scene_bank, trajectories, np.arange(8), np.arange(8) % T, KEYS, max_depth=10.0
    )
    torch.manual_seed(0)
    module = DQNModule(TINY_NETWORK, TINY_OBSERVATION, cql_alpha=1.0, online_cql_alpha=0.0)
    with pytest.warns(UserWarning, match="log"):  # self.log without a trainer
        offline = module.training_step(batch, 0)
    module.online = True
    with pytest.warns(UserWarning, match="log"):
        online = module.training_step(batch, 0)
    obs = {key: batch[key] for key in module.model.keys}
    penalty = cql_regularizer(module.model(obs), batch["action"], 1.0)
    assert (offline - online).item() == pytest.approx(penalty.item(), rel=1e-5) and penalty > 0


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (DQNModule, {"gamma": 1.5}, "model.gamma"),
        (DQNModule, {"loss": "l1"}, "model.loss"),
        (DQNModule, {"cql_alpha": -1.0}, "model.cql_alpha"),
        (SACModule, {"tau": 2.0}, "model.tau"),
        (SACModule, {"critic_learning_rate": 0.0}, "model.critic_learning_rate"),
    ],
)
def test_bad_hyperparameters_name_the_key(cls, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cls(TINY_NETWORK, TINY_OBSERVATION, **kwargs)


# --- experiment configs -----------------------------------------------------------------------


@pytest.mark.parametrize("name", MATCHING_DT)
def test_each_baseline_has_its_dt_config_s_data_observation_and_budget(name):
    config, dt = load_config(name), load_config(MATCHING_DT[name])
    assert "observation" not in config["model"]["init_args"]  # the encoders' defaults, as the DT
    assert "observation" not in dt["model"]["init_args"]
    for key in ("dataset", "categories", "behaviour"):
        assert config["data"][key] == dt["data"][key]
    assert config["evaluation"] == dt["evaluation"]
    assert config["model"]["init_args"]["method"] == name.replace("_", "-")
    online, dt_online = config["online"], dt["online"]
    if dt_online is None:
        assert online is None
        assert config["trainer"]["max_epochs"] == dt["trainer"]["max_epochs"]
        assert config["data"]["buffer_size"] == dt["data"]["buffer_size"]
        return
    for key in ("episodes_per_rollout", "max_episodes"):
        assert online[key] == dt_online[key]
    if name == "reinforce":  # on-policy: the buffer is the latest rollout
        assert config["data"]["buffer_size"] == online["episodes_per_rollout"]
        assert config["data"]["batch_size"] <= config["data"]["buffer_size"]
    else:
        assert config["data"]["buffer_size"] == dt["data"]["buffer_size"]
    from_scratch = MATCHING_DT[name] == "dt_online_random"
    assert online["start_epoch"] == (1 if from_scratch else dt_online["start_epoch"])
    assert config["trainer"]["max_epochs"] == online["start_epoch"] + 100


def test_the_markov_token_is_as_wide_as_the_dt_s():
    assert QNetworkConfig().embed_dim == DTConfig().n_embd


# --- activeview fit ---------------------------------------------------------------------------

TINY_OVERRIDES = {
    "model": {
        "init_args": {
            "network": {"embed_dim": 32, "hidden": [32]},
            "observation": {
                "rgb": {"image_size": 16, "channels": [8, 16], "features": 16},
                "depth": {"image_size": 16, "channels": [8, 16], "features": 16},
                "target": {"hidden": 16, "features": 16},
            },
        }
    },
    "data": {
        "batch_size": 8,
        "steps_per_epoch": 1,
        "val_episodes": 4,
        "val_batch_size": 4,
        "cache_dir": None,
    },
    "trainer": {
        "accelerator": "cpu",
        "devices": 1,
        "num_sanity_val_steps": 0,
        "enable_progress_bar": False,
        "enable_model_summary": False,
        "log_every_n_steps": 1,
    },
    "evaluation": {"episodes": 4},
}


@pytest.fixture(scope="module")
def tracking_root(tmp_path_factory) -> Path:
    """One embedded MLflow store for all the runs, its schema created before they are timed."""
    root = tmp_path_factory.mktemp("markov-mlruns")
    MlflowClient(store_uri(root)).search_experiments()
    return root


def store_uri(root: Path) -> str:
    return resolve_tracking_uri(TrackingConfig(root=str(root)))[0]


def tiny_fit_args(name: str, dataset: Path, tracking_root: Path, tmp_path: Path) -> list[str]:
    """`activeview fit` arguments of a baseline's config at the tiny sizes and budget."""
    config = load_config(name)
    overrides = dict(TINY_OVERRIDES)
    if config["online"] is None:
        overrides["trainer"] = {**overrides["trainer"], "max_epochs": 1}
    else:  # one offline epoch, then one online epoch on a rollout of 4 episodes
        overrides["online"] = {"start_epoch": 1, "episodes_per_rollout": 4, "max_episodes": 4}
        overrides["trainer"] = {**overrides["trainer"], "max_epochs": 2}
    buffer = 4 if name == "reinforce" else 16  # REINFORCE: the buffer is one rollout
    overrides["data"] = {**overrides["data"], "buffer_size": buffer, "batch_size": 4}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(overrides))
    args = ["--config", str(EXPERIMENTS / f"{name}.yaml"), "--config", str(path)]
    return args + ["--data.dataset", str(dataset), "--tracking.root", str(tracking_root)]


@pytest.mark.parametrize("name", MATCHING_DT)
def test_every_baseline_config_trains_validates_and_evaluates(
    name, tiny_dataset, tracking_root, tmp_path
):
    config = load_config(name)
    report = fit(tiny_fit_args(name, tiny_dataset, tracking_root, tmp_path)).report
    assert report.policy == name.replace("_", "-")
    assert 0.0 <= report.overall.reward_mean <= T
    (run,) = find_runs(store_uri(tracking_root), config["tracking"]["experiment"])
    assert run.tags["method"] == report.policy
    assert "val/reward_mean" in run.metrics and "test/reward_mean" in run.metrics
    # The diagnostics of every policy module; the RTG curve only of return-conditioned ones.
    diagnostics = {"data/sampler_ess", "val/x_expert", "val/oracle_agreement", "val/regret"}
    assert diagnostics | {"train_plans/x_expert", "generalisation_gap"} <= set(run.metrics)
    assert not any(key.startswith("rtg/") for key in run.metrics)
    assert "figures/val_rtg_curve.png" not in run.artifacts
    if config["online"] is not None:
        assert run.metrics["online/episodes"] == 4
    checkpoint = tracking_root / "checkpoints" / run.run_id / report.checkpoint
    module = load_module(checkpoint, read_manifest(tiny_dataset)["world_hash"])
    assert isinstance(module, MarkovModule) and module.hparams.method == report.policy
    assert module.context == 1 and module.horizon == T
    assert module.batch_kind == ("episodes" if name == "reinforce" else "transitions")
    assert isinstance(module.policy(), MarkovPolicy)


def test_a_shared_encoder_checkpoint_loads_shared(tiny_dataset, tmp_path):
    args = tiny_fit_args("cql_sac_online", tiny_dataset, tmp_path / "mlruns", tmp_path)
    outcome = fit([*args, "--model.init_args.shared_encoder", "true"])
    (run,) = find_runs(store_uri(tmp_path / "mlruns"), "cql-sac-online")
    checkpoint = tmp_path / "mlruns" / "checkpoints" / run.run_id / outcome.report.checkpoint
    module = load_module(checkpoint, read_manifest(tiny_dataset)["world_hash"])
    assert module.hparams.shared_encoder and run.params["model.init_args.shared_encoder"] == "True"
    assert module.model.observation is module.q1.observation is module.q2.observation
    assert module.q1_target.observation is module.q2_target.observation
