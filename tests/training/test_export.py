"""``activeview dataset export-minari``: the offline buffer as a Minari dataset, read back by
Minari itself."""

import gymnasium as gym
import minari
import numpy as np
import pytest

from activeview.cli.main import main
from activeview.data import load_bank
from activeview.envs import ENV_ID
from activeview.envs.episodes import select_episodes
from activeview.training.collect import collect_trajectories
from activeview.training.export import export_minari

HORIZON = 10


def export(capsys, dataset, *argv):
    code = main(["dataset", "export-minari", "--dataset", str(dataset), *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def buffer(dataset, policy, episodes, seed, images=False):
    """The DT's offline buffer of the same policy, episodes and seed."""
    bank = load_bank(dataset, splits=["train"], images=images)
    pool = select_episodes(bank, split="train")
    return bank, collect_trajectories(bank, policy, pool, episodes, HORIZON, seed, None, "")


def test_export_without_images_reads_back_as_the_offline_buffer(
    capsys, tiny_dataset, tmp_path, monkeypatch
):
    code, out, _ = export(
        capsys, tiny_dataset, "--policy", "expert", "--episodes", 12, "--seed", 3, "--no-images",
        "--out", tmp_path, "--dataset-id", "activeview/tiny-expert-v0",
    )  # fmt: skip
    assert code == 0 and "12 expert episodes, 120 steps" in out
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("activeview/tiny-expert-v0")
    _, trajectories = buffer(tiny_dataset, "expert", 12, 3)

    assert dataset.total_episodes == 12 and dataset.total_steps == 12 * HORIZON
    assert set(dataset.observation_space.spaces) == {"target"}
    assert dataset.action_space == gym.spaces.Discrete(7)
    assert dataset.env_spec.id == ENV_ID
    for i, episode in enumerate(dataset.iterate_episodes()):
        assert episode.observations["target"].shape == (HORIZON + 1, 9)
        assert episode.actions.shape == (HORIZON,)
        np.testing.assert_array_equal(episode.actions, trajectories.action[i])
        np.testing.assert_array_equal(episode.rewards, trajectories.reward[i])
        np.testing.assert_array_equal(episode.infos["pose"], trajectories.pose[i])
        assert episode.truncations[-1] and not episode.truncations[:-1].any()
        assert not episode.terminations.any()


def test_the_recovered_env_restarts_an_exported_episode(
    capsys, tiny_dataset, tmp_path, monkeypatch
):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))  # the root without --out
    code, _, _ = export(capsys, tiny_dataset, "--policy", "random", "--episodes", 4, "--no-images")
    assert code == 0
    dataset = minari.load_dataset(f"activeview/{tiny_dataset.name}-random-v0")
    env = dataset.recover_environment()
    assert env.spec.kwargs["split"] == "train" and env.spec.kwargs["images"] is False
    assert dataset.recover_environment(eval_env=True).spec.kwargs["split"] == "test"
    (metadata,) = dataset.storage.get_episode_metadata([2])
    episode = dataset[2]
    obs, _ = env.reset(options=metadata["options"])
    rewards = [env.step(int(action))[1] for action in episode.actions]
    np.testing.assert_array_equal(obs["target"], episode.observations["target"][0])
    np.testing.assert_allclose(rewards, episode.rewards)


def test_images_are_exported_losslessly_in_chunks(tiny_dataset, tmp_path, monkeypatch):
    written = export_minari(
        tiny_dataset, tmp_path, "oracle", 5, seed=1, dataset_id="images-v0", chunk=2
    )
    assert written.episodes == 5 and written.path == tmp_path / "images-v0"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("images-v0")
    bank, trajectories = buffer(tiny_dataset, "oracle", 5, 1, images=True)
    assert set(dataset.observation_space.spaces) == {"rgb", "depth", "target"}
    assert [episode.id for episode in dataset.iterate_episodes()] == list(range(5))
    for i, episode in enumerate(dataset.iterate_episodes()):
        pose = trajectories.pose[i]
        assert episode.observations["rgb"].dtype == np.uint8
        np.testing.assert_array_equal(episode.observations["rgb"], bank.rgb[pose])
        assert episode.observations["depth"].shape == (HORIZON + 1, *bank.image_size, 1)
        np.testing.assert_array_equal(episode.rewards, trajectories.reward[i])


def test_an_existing_dataset_is_never_overwritten_and_a_failed_export_leaves_nothing(
    capsys, tiny_dataset, tmp_path, monkeypatch
):
    args = ("--episodes", 2, "--no-images", "--out", tmp_path, "--dataset-id", "kept-v0")
    assert export(capsys, tiny_dataset, *args)[0] == 0
    code, _, err = export(capsys, tiny_dataset, *args)
    assert code == 2 and "kept-v0 already exists" in err and "--dataset-id" in err
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    assert minari.load_dataset("kept-v0").total_episodes == 2

    def crash(self, buffer):
        raise OSError("disk full")

    monkeypatch.setattr(minari.MinariDataset, "update_dataset_from_buffer", crash)
    with pytest.raises(OSError, match="disk full"):
        export_minari(tiny_dataset, tmp_path, "random", 3, 0, dataset_id="lost-v0", chunk=1)
    assert not (tmp_path / "lost-v0").exists()
    code, _, err = export(capsys, tiny_dataset, "--dataset-id", "not an id")
    assert code == 2 and "--dataset-id 'not an id': Malformed dataset ID" in err
