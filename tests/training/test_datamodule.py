"""The Lightning datamodule: config checks, setup on a real dataset, batches, seeding, resume."""

import io
import json
from types import SimpleNamespace

import lightning as L
import numpy as np
import pytest
import torch
from jsonargparse import ArgumentParser
from lightning.pytorch.callbacks import ModelCheckpoint

from activeview.data import DatasetError
from activeview.envs.episodes import select_episodes
from activeview.training import datamodule as datamodule_module
from activeview.training.datamodule import TrajectoryDataModule

SMALL = {
    "buffer_size": 32,
    "batch_size": 8,
    "steps_per_epoch": 3,
    "context": 4,
    "val_episodes": 5,
    "val_batch_size": 2,
}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return str(tmp_path_factory.mktemp("buffers"))


@pytest.fixture(scope="module")
def datamodule(tiny_dataset, cache_dir):
    """Set up for real: the tiny dataset loaded from disk, an expert buffer collected."""
    dm = TrajectoryDataModule(dataset=str(tiny_dataset), cache_dir=cache_dir, **SMALL)
    dm.setup("fit")
    return dm


@pytest.fixture
def fresh(datamodule, tiny_dataset, cache_dir, monkeypatch):
    """Datamodules of the tiny dataset that reuse the loaded bank instead of reading it again."""
    monkeypatch.setattr(datamodule_module, "load_bank", lambda *args, **kwargs: datamodule.bank)

    def make(**overrides):
        config = {"dataset": str(tiny_dataset), "cache_dir": cache_dir, **SMALL, **overrides}
        return TrajectoryDataModule(**config)

    return make


def batches(dm, rank=0, epoch=0):
    dm.setup("fit")
    dm.trainer = SimpleNamespace(global_rank=rank, current_epoch=epoch)
    try:
        return list(dm.train_dataloader())
    finally:
        dm.trainer = None


def same_batches(a, b) -> bool:
    return all(torch.equal(x[key], y[key]) for x, y in zip(a, b, strict=True) for key in x) and all(
        x.keys() == y.keys() for x, y in zip(a, b, strict=True)
    )


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"sampler": "rank"}, "unknown data.sampler 'rank'"),
        ({"window_starts": "any"}, "unknown data.window_starts 'any'"),
        (
            {"buffer_size": 16, "batch_size": 32},
            r"data.buffer_size \(N=16\) is smaller than data.batch_size \(32\)",
        ),
        ({"context": 12}, r"data.context \(12\) exceeds data.horizon \(10\)"),
        ({"val_episodes": 0}, "data.val_episodes must be at least 1"),
        ({"keys": ["rgb", "semantic"]}, "data.keys must be distinct names"),
        ({"behaviour": "human"}, "unknown data.behaviour 'human'"),
        ({"categories": ["garage"]}, "data.categories: unknown category 'garage'"),
        ({"variance_floor": -1.0}, "data.variance_floor must be non-negative"),
        ({"sampler": "top", "top_fraction": 0.0}, r"data.top_fraction must lie in \(0, 1\]"),
        ({"top_within": "room"}, "unknown data.top_within 'room': expected one of buffer, plan"),
        ({"max_depth": 0.0}, "data.max_depth must be positive"),
        ({"teacher": "expert"}, "unknown data.teacher 'expert'"),
        ({"behaviour": {"oracle": 0.5, "human": 0.5}}, "unknown data.behaviour 'human'"),
        ({"behaviour": {"oracle": 0.5, "expert": 0.4}}, "shares must be non-negative and sum to 1"),
        ({"behaviour_noise": 2.0}, r"data.behaviour_noise \(an epsilon\) must lie in \[0, 1\]"),
        (
            {"teacher": "oracle", "batch_kind": "transitions"},
            "data.teacher labels context windows, not data.batch_kind='transitions'",
        ),
    ],
)
def test_config_errors_are_raised_at_construction(overrides, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        TrajectoryDataModule(dataset=str(tmp_path / "absent"), **overrides)


def test_the_window_spec_weighs_trajectories_with_every_sampler_key(tmp_path):
    returns = np.arange(8.0)  # one step each: the best quarter is the last two
    pose_plan = np.array([0, 0, 0, 0, 0, 0, 1, 1])  # the two best start in plan 1
    starts = np.arange(8)[:, None]
    trajectories = SimpleNamespace(reward=returns[:, None], pose=starts)
    data = TrajectoryDataModule(dataset=str(tmp_path), sampler="top", top_fraction=0.25)
    expected = np.r_[np.zeros(6), 0.5, 0.5]
    np.testing.assert_allclose(data.window_spec.weights(trajectories, pose_plan), expected)
    data = TrajectoryDataModule(
        dataset=str(tmp_path), sampler="top", top_fraction=0.25, top_within="plan"
    )
    # plan 0 keeps ceil(1.5) = 2 of its six, plan 1 ceil(0.5) = 1 of its two
    expected = np.r_[np.zeros(4), 1, 1, 0, 1] / 3
    np.testing.assert_allclose(data.window_spec.weights(trajectories, pose_plan), expected)
    data = TrajectoryDataModule(dataset=str(tmp_path), sampler="return", return_temperature=0.5)
    expected = np.exp(returns / 0.5) / np.exp(returns / 0.5).sum()
    np.testing.assert_allclose(data.window_spec.weights(trajectories, pose_plan), expected)


def test_constructor_arguments_are_config_keys():
    parser = ArgumentParser()
    parser.add_class_arguments(TrajectoryDataModule, "data")
    config = parser.parse_args(["--data.keys=[rgb, target]", "--data.categories=[bathroom]"])
    dm = parser.instantiate_classes(config).data
    assert dm.keys == ("rgb", "target") and dm.categories == ("bathroom",)
    assert (
        dm.buffer.capacity == 2000 and dm.sampler == "variance" and dm.dataset == "data/quickstart"
    )


def test_a_missing_dataset_fails_at_setup_with_the_loaders_error(tmp_path):
    with pytest.raises(DatasetError, match="does not exist: build it"):
        TrajectoryDataModule(dataset=str(tmp_path / "absent"), **SMALL).setup("fit")


def test_setup_exposes_the_bank_episodes_and_offline_buffer(datamodule, tiny_dataset):
    dm = datamodule
    assert len(dm.buffer) == dm.buffer.added == 32 and dm.buffer.trajectories.horizon == 10
    np.testing.assert_array_equal(dm.train_episode_ids, select_episodes(dm.bank, split="train"))
    assert np.isin(dm.buffer.trajectories.episode, dm.train_episode_ids).all()
    assert np.isin(dm.val_episode_ids, select_episodes(dm.bank, split="val")).all()
    assert dm.val_episode_ids.shape == (5,)
    manifest = json.loads((tiny_dataset / "manifest.json").read_text())
    assert dm.world_hash == manifest["world_hash"] and len(dm.dataset_key) == 16
    assert dm.keys == ("rgb", "depth", "target", "target_class")


def test_views_are_stored_at_the_linked_view_sizes_and_batched_at_them(tiny_dataset, cache_dir):
    dm = TrajectoryDataModule(
        dataset=str(tiny_dataset), cache_dir=cache_dir, view_sizes={"rgb": 16}, **SMALL
    )
    dm.setup("fit")
    rendered = dm.bank.depth.shape[1]
    assert dm.bank.rgb.shape[1:] == (16, 16, 3) and rendered > 16
    batch = next(iter(batches(dm)))
    assert batch["rgb"].shape[-3:] == (3, 16, 16)
    assert batch["depth"].shape[-2:] == (rendered, rendered)


def test_a_behaviour_mixture_fills_each_policys_share_of_the_buffer(fresh, datamodule):
    dm = fresh(behaviour={"oracle": 0.25, "expert": 0.75}, behaviour_noise=0.5)
    dm.setup("fit")
    buffer = dm.buffer.trajectories
    assert len(buffer) == 32
    oracle, expert = buffer.take(slice(0, 8)), buffer.take(slice(8, None))
    assert oracle.returns.mean() > datamodule.buffer.trajectories.returns.mean()
    assert not np.array_equal(expert.action, datamodule.buffer.trajectories.action[:24])


def test_behaviour_counts_split_the_buffer_by_largest_remainders():
    assert datamodule_module.behaviour_counts([0.5, 0.5], 7) == [4, 3]
    assert datamodule_module.behaviour_counts([0.2, 0.3, 0.5], 10) == [2, 3, 5]
    assert sum(datamodule_module.behaviour_counts([1 / 3] * 3, 100)) == 100


def test_the_oracle_teacher_covers_every_training_target(fresh):
    dm = fresh(teacher="oracle")
    batch = batches(dm)[0]
    assert batch["teacher_q"].shape == (*batch["action"].shape, 7)
    assert (batch["teacher_q"][batch["mask"]].amax(-1) > 0).any()


def test_teacher_windows_say_whether_the_student_collected_their_trajectory(fresh):
    dm = fresh(teacher="oracle", buffer_size=8, keys=["target"])
    assert not any(batch["rollout"].any() for batch in batches(dm))
    rollout = dm.buffer.trajectories.take(np.full(4, 3))  # 4 online trajectories, all one
    dm.add_trajectories(rollout)
    for batch in batches(dm):
        collected = batch["rollout"]
        assert collected.shape == batch["action"].shape[:1]
        same = (batch["action"] == torch.from_numpy(rollout.action[0])[batch["timestep"]]).all(1)
        assert same[collected].all()


def test_an_epoch_yields_steps_per_epoch_batches_of_the_model_format(datamodule):
    loader = datamodule.train_dataloader()
    epoch = list(loader)
    assert len(loader) == len(epoch) == 3
    shapes = {key: (tuple(value.shape), value.dtype) for key, value in epoch[0].items()}
    assert shapes == {
        "rgb": ((8, 4, 3, 96, 96), torch.uint8),
        "depth": ((8, 4, 1, 96, 96), torch.float16),
        "target": ((8, 4, 9), torch.float32),
        "target_class": ((8, 4), torch.int64),
        "rtg": ((8, 4), torch.float32),
        "timestep": ((8, 4), torch.int64),
        "action": ((8, 4), torch.int64),
        "mask": ((8, 4), torch.bool),
    }
    assert all(batch["mask"].all() for batch in epoch)  # "full" windows: no padding
    assert max(float(batch["depth"].max()) for batch in epoch) <= 10.0


def test_windows_depend_on_seed_epoch_and_rank_only(datamodule, fresh):
    first = batches(datamodule)
    assert same_batches(first, batches(datamodule))
    assert same_batches(first, batches(fresh(keys=datamodule.keys)))
    assert not same_batches(first, batches(datamodule, epoch=1))
    assert not same_batches(first, batches(datamodule, rank=1))
    assert not same_batches(first, batches(fresh(seed=1)))


def test_training_draws_from_the_buffers_current_contents(fresh):
    dm = fresh(buffer_size=8, keys=["target"])
    dm.setup("fit")
    only = dm.buffer.trajectories.take(np.full(8, 3))  # the whole buffer: one trajectory
    dm.add_trajectories(only)
    assert dm.buffer.added == 16
    for batch in batches(dm):
        expected = torch.from_numpy(only.action[0])[batch["timestep"]]
        assert torch.equal(batch["action"], expected)


def test_the_state_round_trips_through_a_safe_checkpoint_load(datamodule, fresh, monkeypatch):
    file = io.BytesIO()
    torch.save(datamodule.state_dict(), file)
    file.seek(0)
    state = torch.load(file, weights_only=True)
    restored = fresh()
    restored.load_state_dict(state)

    def no_collection(*args, **kwargs):
        raise AssertionError("collected although a buffer was restored")

    monkeypatch.setattr(datamodule_module, "collect_trajectories", no_collection)
    restored.setup("fit")
    assert restored.buffer.added == datamodule.buffer.added
    for name, value in datamodule.buffer.trajectories.to_arrays().items():
        np.testing.assert_array_equal(restored.buffer.trajectories.to_arrays()[name], value)
    with pytest.raises(ValueError, match="collected on another dataset"):
        restored.load_state_dict({**state, "dataset_key": "0123456789abcdef"})
    with pytest.raises(ValueError, match="resume with the same data.horizon"):
        fresh(horizon=8, context=4).load_state_dict(state)


def test_validation_batches_are_the_fixed_val_episode_ids(datamodule):
    loaded = list(datamodule.val_dataloader())
    assert [batch.dtype for batch in loaded] == [torch.int64] * 3
    assert [len(batch) for batch in loaded] == [2, 2, 1]
    np.testing.assert_array_equal(torch.cat(loaded).numpy(), datamodule.val_episode_ids)


class Recorder(L.LightningModule):
    """Records the windows of every training step."""

    def __init__(self) -> None:
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(1))
        self.seen: list[tuple[int, dict[str, torch.Tensor]]] = []

    def training_step(self, batch, batch_idx):
        self.seen.append((self.current_epoch, batch))
        return (self.weight * batch["rtg"].mean()).sum()

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)


class GrowBuffer(L.Callback):
    """Stands in for online fine-tuning: changes the buffer at every epoch end."""

    def on_train_epoch_end(self, trainer, pl_module):
        dm = trainer.datamodule
        dm.add_trajectories(dm.buffer.trajectories.take(np.arange(trainer.current_epoch + 3)))


def fit(dm, root, ckpt_path=None) -> Recorder:
    module = Recorder()
    trainer = L.Trainer(
        max_epochs=3,
        accelerator="cpu",
        devices=1,
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
        default_root_dir=root,
        callbacks=[
            GrowBuffer(),
            ModelCheckpoint(dirpath=root, filename="{epoch}", save_top_k=-1, every_n_epochs=1),
        ],
    )
    trainer.fit(module, datamodule=dm, ckpt_path=ckpt_path)
    return module


@pytest.mark.filterwarnings("ignore::UserWarning")  # Lightning's notes on this minimal setup
def test_resuming_from_an_epoch_checkpoint_replays_the_same_batches(fresh, tmp_path):
    first, again = fresh(keys=["target"]), fresh(keys=["target"])
    straight = fit(first, tmp_path)
    resumed = fit(again, tmp_path, ckpt_path=tmp_path / "epoch=1.ckpt")
    assert [epoch for epoch, _ in resumed.seen] == [2, 2, 2]
    expected = [batch for epoch, batch in straight.seen if epoch == 2]
    assert same_batches(expected, [batch for _, batch in resumed.seen])
    assert again.buffer.added == first.buffer.added == 32 + 3 + 4 + 5
    np.testing.assert_array_equal(again.buffer.trajectories.pose, first.buffer.trajectories.pose)
