"""The online stage through ``activeview fit``: rollouts reach the buffer, resume is exact, DDP.

Runs the tiny experiment (configs/experiment/tiny.yaml: one offline epoch, then two online
epochs of 4 rollouts) on the tiny world, mostly with the target encoder only (fast).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lightning.pytorch.callbacks import Callback

import activeview.cli.fit as fit_module
from activeview.cli.fit import fit
from activeview.tracking import find_runs
from activeview.training.checkpoints import checkpoint_meta
from activeview.training.online import OnlineFinetuning

REPO = Path(__file__).resolve().parents[2]


def store(root: Path) -> str:
    return f"sqlite:///{root / 'mlflow.db'}"


class Built(list):
    """The LightningCLI objects ``fit`` builds, in order. Callbacks in ``first`` go first in
    the next one's trainer (before Lightning's own, so they act before anything logs)."""

    def __init__(self) -> None:
        super().__init__()
        self.first: list[Callback] = []


@pytest.fixture
def built(monkeypatch) -> Built:
    clis = Built()
    build = fit_module.build_cli

    def capture(args):
        cli = build(args)
        cli.trainer.callbacks[:0], clis.first = clis.first, []
        clis.append(cli)
        return cli

    monkeypatch.setattr(fit_module, "build_cli", capture)
    return clis


def online_callback(trainer) -> OnlineFinetuning:
    return next(c for c in trainer.callbacks if isinstance(c, OnlineFinetuning))


def test_a_fast_dev_run_rolls_out_into_the_buffer_and_switches_to_online(
    tiny_dataset, tmp_path, built, tiny_args
):
    root = tmp_path / "mlruns"
    assert fit([*tiny_args(tiny_dataset, root), "--trainer.fast_dev_run", "true"]) is None
    cli = built[-1]
    callback = online_callback(cli.trainer)
    assert cli.trainer.global_step == 1
    assert callback.episodes_done == 4  # one rollout of online.episodes_per_rollout
    assert cli.model.online
    assert cli.datamodule.buffer.added == 64 + 4  # the offline N, then the rollout
    assert float(cli.trainer.callback_metrics["online/episodes"]) == 4.0
    assert "online/reward_mean" in cli.trainer.callback_metrics
    assert not root.exists()  # a smoke test records no run


class Interrupted(RuntimeError):
    """Stands in for a crash (a killed job) at the start of an epoch."""


class CrashAt(Callback):
    def __init__(self, epoch: int) -> None:
        self.epoch = epoch

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        if trainer.current_epoch == self.epoch:
            raise Interrupted(f"interrupted at the start of epoch {self.epoch}")


def buffer_arrays(cli) -> dict[str, np.ndarray]:
    state = cli.datamodule.buffer.state_dict()
    return {"added": np.asarray(state["added"]), **state["trajectories"]}


def test_a_resumed_run_equals_the_uninterrupted_one(
    tiny_dataset, mlflow_root, built, tiny_args, target_only
):
    base = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--evaluation", "null"]
    fit([*base, "--tracking.experiment", "whole"])
    whole = built[-1]

    # Crash before epoch 1 trains: the last checkpoint holds epoch 0 and the first rollout.
    built.first = [CrashAt(1)]
    with pytest.raises(Interrupted):
        fit([*base, "--tracking.experiment", "resumed"])
    (crashed,) = find_runs(store(mlflow_root), "resumed", finished_only=False)
    assert crashed.status == "FAILED"
    last = mlflow_root / "checkpoints" / crashed.run_id / "last.ckpt"
    assert checkpoint_meta(last)["run_id"] == crashed.run_id

    fit([*base, "--tracking.experiment", "resumed", "--ckpt_path", str(last)])
    resumed = built[-1]

    weights, again = whole.model.state_dict(), resumed.model.state_dict()
    assert weights.keys() == again.keys()
    assert all(torch.equal(weights[name], again[name]) for name in weights)
    first, second = buffer_arrays(whole), buffer_arrays(resumed)
    assert first.keys() == second.keys()
    assert all(np.array_equal(first[name], second[name]) for name in first)
    assert online_callback(resumed.trainer).episodes_done == 8
    assert online_callback(whole.trainer).episodes_done == 8
    assert resumed.model.online

    # One MLflow run, continued, with exactly the uninterrupted run's metric histories.
    (reference,) = find_runs(store(mlflow_root), "whole")
    (run,) = find_runs(store(mlflow_root), "resumed")
    assert run.run_id == crashed.run_id and run.status == "FINISHED"
    keys = sorted(reference.metrics)
    assert keys == sorted(run.metrics)
    assert {"train/loss", "val/reward_mean", "online/episodes"} <= set(keys)
    reference = find_runs(store(mlflow_root), "whole", metric_keys=keys)[0]
    run = find_runs(store(mlflow_root), "resumed", metric_keys=keys)[0]
    assert run.history == reference.history


class BufferProbe(Callback):
    """Saves what each rank ends training with to ``<out>/rank<r>.pt`` (for the DDP test)."""

    def __init__(self, out: str) -> None:
        self.out = out

    def on_fit_end(self, trainer, pl_module) -> None:
        online = next(c for c in trainer.callbacks if isinstance(c, OnlineFinetuning))
        state = {
            "buffer": trainer.datamodule.buffer.state_dict(),
            "episodes_done": online.episodes_done,
            "online": pl_module.online,
            "weights": pl_module.state_dict(),
            "val": float(trainer.callback_metrics["val/reward_mean"]),
        }
        Path(self.out).mkdir(parents=True, exist_ok=True)
        torch.save(state, Path(self.out) / f"rank{trainer.global_rank}.pt")


def ddp_fit(dataset: Path, root: Path, probe: Path, tiny_args, target_only, *trainer) -> list:
    """The command line of a tiny DDP fit on CPU (gloo) whose ranks save their end state."""
    return [
        sys.executable,
        "-m",
        "activeview.cli.main",
        "fit",
        *tiny_args(dataset, root),
        *target_only,
        *("--evaluation", "null"),
        *("--trainer.strategy", "ddp"),
        *("--trainer.accelerator", "cpu"),
        *trainer,
        "--trainer.callbacks+=test_online.BufferProbe",
        f"--trainer.callbacks.out={probe}",
    ]


def ddp_env(**variables: str) -> dict[str, str]:
    """This environment, without any scheduler's, with the probe importable."""
    path = os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "MLFLOW_"))}
    return env | {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"} | variables


def assert_ranks_agree(probe: Path, mlflow_root: Path) -> None:
    """Both ranks end with one buffer, one model and one validation; MLflow has one run."""
    ranks = [torch.load(probe / f"rank{r}.pt", weights_only=False) for r in (0, 1)]
    for name in ("added", "capacity"):
        assert ranks[0]["buffer"][name] == ranks[1]["buffer"][name]
    trajectories = [rank["buffer"]["trajectories"] for rank in ranks]
    assert all(np.array_equal(trajectories[0][k], trajectories[1][k]) for k in trajectories[0])
    assert ranks[0]["buffer"]["added"] == 64 + 8
    assert [rank["episodes_done"] for rank in ranks] == [8, 8]
    assert all(rank["online"] for rank in ranks)
    assert ranks[0]["val"] == ranks[1]["val"]  # every rank summarises all ranks' episodes
    assert all(
        torch.equal(ranks[0]["weights"][k], ranks[1]["weights"][k]) for k in ranks[0]["weights"]
    )

    (run,) = find_runs(store(mlflow_root), "tiny", metric_keys=["val/reward_mean", "train/loss"])
    epochs = 3
    assert len(run.history["val/reward_mean"]) == epochs  # once per epoch, not once per rank
    assert len(run.history["train/loss"]) == epochs * 3


@pytest.mark.slow
def test_ddp_ranks_share_one_buffer_and_log_validation_once(
    tiny_dataset, mlflow_root, tmp_path, tiny_args, target_only
):
    probe = tmp_path / "probe"
    command = ddp_fit(
        tiny_dataset, mlflow_root, probe, tiny_args, target_only, "--trainer.devices", "2"
    )
    done = subprocess.run(
        command, env=ddp_env(), cwd=REPO, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert_ranks_agree(probe, mlflow_root)


@pytest.mark.slow
def test_two_nodes_of_one_device_train_as_one_ddp_run(
    tiny_dataset, mlflow_root, tmp_path, tiny_args, target_only
):
    """``--trainer.num_nodes 2``: one process per node, as srun starts them on SLURM, here two
    processes on loopback told their node by the variables a launcher sets."""
    probe = tmp_path / "probe"
    command = ddp_fit(
        tiny_dataset,
        mlflow_root,
        probe,
        tiny_args,
        target_only,
        *("--trainer.num_nodes", "2", "--trainer.devices", "1"),
    )
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        port = str(free.getsockname()[1])
    nodes = [
        subprocess.Popen(
            command,
            env=ddp_env(
                MASTER_ADDR="127.0.0.1",
                MASTER_PORT=port,
                WORLD_SIZE="2",
                NODE_RANK=str(rank),
                LOCAL_RANK="0",
            ),
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for rank in (0, 1)
    ]
    outputs = [node.communicate(timeout=600)[0] for node in nodes]
    for node, output in zip(nodes, outputs, strict=True):
        assert node.returncode == 0, output[-3000:]
    assert_ranks_agree(probe, mlflow_root)


def test_neither_the_buffer_nor_the_rollouts_start_from_a_heldout_pose(
    tiny_dataset, tmp_path, built, tiny_args, target_only, monkeypatch
):
    from activeview.envs.episodes import is_heldout_pose
    from activeview.training import datamodule as datamodule_module

    added = {}
    collect = datamodule_module.collect_trajectories

    def offline(*args, **kwargs):
        added["offline"] = collect(*args, **kwargs)
        return added["offline"]

    def online(self, trajectories):
        added.setdefault("online", []).append(trajectories)
        self.buffer.extend(trajectories)

    monkeypatch.setattr(datamodule_module, "collect_trajectories", offline)
    monkeypatch.setattr(datamodule_module.TrajectoryDataModule, "add_trajectories", online)
    fraction = 0.5  # half the starts held out: a leak would show in most rollouts
    args = [*tiny_args(tiny_dataset, tmp_path / "mlruns"), *target_only]
    fit([*args, "--data.heldout_fraction", str(fraction), "--trainer.fast_dev_run", "true"])
    bank = built[-1].datamodule.bank
    trajectories = [added["offline"], *added["online"]]
    assert [len(t) for t in trajectories] == [64, 4]
    for trajectory in trajectories:
        start = trajectory.pose[:, 0]
        plan = bank.pose_plan[start]
        local = start - bank.pose_offset[plan]
        names = [bank.plan_names[p] for p in plan]
        assert all(name.split("/")[1].startswith("train-") for name in names)
        assert not any(
            is_heldout_pose(name, int(pose), fraction)
            for name, pose in zip(names, local, strict=True)
        )
    # The pools they were drawn from did hold out starts: the test is not vacuous.
    assert built[-1].datamodule.heldout_episode_ids.size > 20
