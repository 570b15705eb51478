"""`activeview fit` end to end: what MLflow holds, config and checkpoint errors, evaluate.

One tiny DT-Online-Expert run (configs/experiment/tiny.yaml, all encoders on) is shared by the
read-back and checkpoint tests; the error tests stop before any work and must leave the
tracking root uncreated.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import pytest
import torch
import yaml

from activeview.cli.fit import build_cli, fit
from activeview.cli.main import main
from activeview.data import load_bank
from activeview.envs.episodes import select_episodes
from activeview.evaluation.report import EvaluationReport
from activeview.tracking import RunRecord, find_runs
from activeview.training import datamodule as datamodule_module

REPO = Path(__file__).resolve().parents[2]
EXPERIMENT = "readback"
METRICS = ("train/loss", "train/entropy", "val/reward_mean", "online/reward_mean")


def store(root: Path) -> str:
    return f"sqlite:///{root / 'mlflow.db'}"


def run(capsys, *argv) -> tuple[int, str, list[str]]:
    """Exit code, stdout, and the stderr lines that report an error."""
    code = main([str(arg) for arg in argv])
    out = capsys.readouterr()
    return code, out.out, [line for line in out.err.splitlines() if "error" in line.lower()]


@dataclass(frozen=True)
class Trained:
    root: Path
    report: EvaluationReport
    offline_report: EvaluationReport
    reports: dict[str, EvaluationReport]
    run: RunRecord

    @property
    def checkpoints(self) -> Path:
        return self.root / "checkpoints" / self.run.run_id

    def artifact(self, name: str) -> Path:
        return Path(url2pathname(urlparse(self.run.artifact_uri).path)) / name


@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory, empty_mlflow_db, tiny_args) -> Trained:
    root = tmp_path_factory.mktemp("fit") / "mlruns"
    root.mkdir()
    shutil.copy(empty_mlflow_db, root / "mlflow.db")
    result = fit([*tiny_args(tiny_dataset, root), "--tracking.experiment", EXPERIMENT])
    (record,) = find_runs(store(root), EXPERIMENT, metric_keys=METRICS)
    assert result.run_id == record.run_id
    return Trained(root, result.report, result.offline_report, result.reports, record)


@pytest.fixture
def no_dataset_load(monkeypatch):
    """Fails the test if the scene bank is loaded (the work a config error must not start)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the dataset was loaded before the config was checked")

    monkeypatch.setattr(datamodule_module, "load_bank", refuse)


# --- What the run holds in MLflow ---------------------------------------------------------------


def test_the_run_is_tagged_and_holds_the_resolved_config_as_params(trained, tiny_dataset):
    run = trained.run
    assert run.status == "FINISHED"
    tags = run.tags
    assert tags["method"] == "dt-online-expert"
    assert tags["category"] == "all"
    assert tags["observation"] == "rgb+depth+target+class"
    assert tags["seed"] == "0"
    assert tags["trainer_precision"] == "32-true"  # tiny.yaml sets none: Lightning's default
    assert len(tags["git_commit"]) == 40
    params = run.params
    assert params["model.init_args.dt.n_layer"] == "1"
    assert params["model.init_args.dt.n_embd"] == "32"
    assert params["model.init_args.observation.rgb.image_size"] == "16"
    assert params["data.dataset"] == str(tiny_dataset)
    assert params["data.buffer_size"] == "64"
    assert params["model.init_args.dt.context"] == "10"  # data.context is linked to it
    assert params["online.max_episodes"] == "8"
    assert params["trainer.max_epochs"] == "3"
    assert params["trainer.gradient_clip_val"] == "1.0"


def test_the_run_is_named_and_records_its_dataset_world_and_detector(trained, tiny_dataset):
    from mlflow.tracking import MlflowClient

    from activeview.data.storage import read_manifest

    manifest = read_manifest(tiny_dataset)
    assert trained.run.name == "dt-online-expert/all/seed0"
    assert trained.run.tags["world_hash"] == manifest["world_hash"]
    assert trained.run.tags["detector_checksum"] == manifest["detector_checksum"]
    client = MlflowClient(store(trained.root))
    experiment = client.get_experiment(trained.run.experiment_id)
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    (logged,) = client.get_run(trained.run.run_id).inputs.dataset_inputs
    assert logged.dataset.digest == manifest["world_hash"]
    assert logged.dataset.name == tiny_dataset.name
    assert str(tiny_dataset.resolve()) in logged.dataset.source


def test_the_logged_mlflow_model_loads_back_and_acts_like_the_best_checkpoint(trained):
    import mlflow
    import mlflow.pytorch

    from activeview.training.checkpoints import load_module

    uri = f"runs:/{trained.run.run_id}/model"
    mlflow.set_tracking_uri(store(trained.root))
    info = mlflow.models.get_model_info(uri)
    inputs = {spec.name: spec for spec in info.signature.inputs.inputs}
    assert {"rtg", "timestep", "action", "rgb", "depth", "target", "mask"} <= set(inputs)
    network = mlflow.pytorch.load_model(uri).eval()
    best = load_module(trained.checkpoints / "best.ckpt", trained.run.tags["world_hash"]).model
    batch = {
        name: torch.zeros((2, *spec.shape[1:]), dtype=getattr(torch, str(spec.type)))
        for name, spec in inputs.items()
        if name != "mask"
    }
    with torch.no_grad():
        assert torch.equal(network(batch), best.eval()(batch))


def test_the_logged_mlflow_model_pins_activeview_and_torch(trained):
    import importlib.metadata

    import mlflow
    import mlflow.pyfunc

    mlflow.set_tracking_uri(store(trained.root))
    requirements = Path(mlflow.pyfunc.get_model_dependencies(f"runs:/{trained.run.run_id}/model"))
    pins = requirements.read_text().split()
    for name in ("activeview", "torch"):
        assert f"{name}=={importlib.metadata.version(name)}" in pins


def test_the_run_logs_training_validation_online_and_test_metrics(trained):
    run = trained.run
    expected = {
        "train/loss",
        "train/entropy",
        "val/reward_mean",
        "val/bathroom/reward_mean",
        "val/kitchen/reward_mean",
        "online/reward_mean",
        "online/episodes",
        "test/reward_mean",
        "test/kitchen/reward_mean",
        "test_offline/reward_mean",
        "train_heldout/reward_mean",
        "train_heldout/kitchen/reward_mean",
        "train_heldout_offline/reward_mean",
    }
    assert expected <= set(run.metrics)
    assert len(run.history["train/loss"]) == 3 * 3  # 3 epochs of 3 steps
    assert [step for step, _ in run.history["val/reward_mean"]] == [2, 5, 8]
    assert len(run.history["online/reward_mean"]) == 2  # two rollouts of 4 episodes
    assert run.metrics["online/episodes"] == 8.0
    assert run.metrics["test/reward_mean"] == pytest.approx(trained.report.overall.reward_mean)


def test_the_run_holds_config_checkpoints_report_and_figures(
    trained, tiny_dataset, capsys, tmp_path
):
    artifacts = set(trained.run.artifacts)
    assert {
        "config.yaml",
        "checkpoints/best.ckpt",
        "checkpoints/last.ckpt",
        "checkpoints/offline.ckpt",
        "evaluation/test.json",
        "evaluation/test_offline.json",
        "evaluation/train_heldout.json",
        "evaluation/train_heldout_offline.json",
    } <= artifacts
    figures = {name for name in artifacts if name.startswith("figures/")}
    assert figures and all(name.endswith(".png") for name in figures)

    config = yaml.safe_load(trained.artifact("config.yaml").read_text())
    assert config["model"]["init_args"]["dt"]["n_layer"] == 1
    assert config["data"]["dataset"] == str(tiny_dataset)
    assert config["online"]["max_episodes"] == 8

    logged = json.loads(trained.artifact("evaluation/test.json").read_text())
    assert logged == json.loads(json.dumps(trained.report.to_json()))
    assert logged["policy"] == "dt-online-expert" and logged["split"] == "test"
    assert logged["checkpoint"] in ("best.ckpt", "last.ckpt")
    offline = json.loads(trained.artifact("evaluation/test_offline.json").read_text())
    assert offline == json.loads(json.dumps(trained.offline_report.to_json()))
    assert offline["policy"] == "dt-online-expert@offline"
    assert offline["checkpoint"] == "offline.ckpt"

    # The same report format as `activeview evaluate --json` (plus the checkpoint's name).
    reference = tmp_path / "expert.json"
    code, _, _ = run(
        capsys,
        "evaluate",
        "--dataset",
        tiny_dataset,
        "--policy",
        "expert",
        "--episodes",
        20,
        "--json",
        reference,
    )
    expected = json.loads(reference.read_text())
    assert code == 0
    assert set(logged) == set(expected) | {"checkpoint"}
    assert set(logged["overall"]) == set(expected["overall"])
    assert set(logged["categories"]) == set(expected["categories"])


def test_evaluate_policy_on_a_checkpoint_reproduces_the_fit_report(
    trained, tiny_dataset, capsys, tmp_path
):
    out = tmp_path / "report.json"
    best = trained.checkpoints / trained.report.checkpoint
    code, stdout, errors = run(
        capsys,
        "evaluate",
        "--dataset",
        tiny_dataset,
        "--policy",
        best,
        "--episodes",
        20,
        "--json",
        out,
    )
    assert code == 0, errors
    assert "dt-online-expert" in stdout
    report = json.loads(out.read_text())
    expected = dataclasses.replace(trained.report, checkpoint=None).to_json()
    assert report == json.loads(json.dumps(expected))


def test_evaluate_target_return_conditions_a_checkpoint_and_is_refused_for_references(
    trained, tiny_dataset, capsys, tmp_path
):
    best = trained.checkpoints / trained.report.checkpoint
    rewards = []
    for target in (0.0, 10.0):
        out = tmp_path / f"target_{target:g}.json"
        arguments = ("--policy", best, "--episodes", 20, "--target-return", target, "--json", out)
        code, _, errors = run(capsys, "evaluate", "--dataset", tiny_dataset, *arguments)
        assert code == 0, errors
        rewards.append(json.loads(out.read_text())["overall"]["reward_mean"])
    # T = 10 is the trained target: the fit's own report.
    assert rewards[1] == pytest.approx(trained.report.overall.reward_mean)
    code, _, errors = run(
        capsys, "evaluate", "--dataset", tiny_dataset, "--policy", "expert", "--target-return", 4
    )
    assert code == 2 and len(errors) == 1
    assert "--target-return conditions a trained Decision Transformer" in errors[0]


def test_evaluate_rtg_targets_gives_the_checkpoints_curve_on_the_reports_episodes(
    trained, tiny_dataset, capsys, tmp_path
):
    best = trained.checkpoints / trained.report.checkpoint
    out = tmp_path / "curve.json"
    arguments = ("--policy", best, "--episodes", 20, "--rtg-targets", 0, 10, "--json", out)
    code, stdout, errors = run(capsys, "evaluate", "--dataset", tiny_dataset, *arguments)
    assert code == 0, errors
    curve = json.loads(out.read_text())
    assert curve["targets"] == [0.0, 10.0] and curve["episodes"] == 20
    assert len(curve["returns"]) == 2 and len(curve["returns"][1]) == 20
    # The report's episodes: at T = 10, the trained target, the fit's own report.
    assert curve["reward_mean"][1] == pytest.approx(trained.report.overall.reward_mean)
    step = curve["metrics"]["rtg/step_0_10"]
    assert step == pytest.approx(curve["reward_mean"][1] - curve["reward_mean"][0])
    assert "rise 0 -> 10" in stdout and curve["transfer"] is None
    # Two checkpoints pool their curves: the same one twice pools to its own step.
    pooled_out = tmp_path / "pooled.json"
    arguments = ("--policy", best, best, "--episodes", 20, "--rtg-targets", 0, 10)
    code, stdout, errors = run(
        capsys, "evaluate", "--dataset", tiny_dataset, *arguments, "--json", pooled_out
    )
    assert code == 0, errors
    pooled = json.loads(pooled_out.read_text())
    assert len(pooled["curves"]) == 2 and pooled["curves"][1]["returns"] == curve["returns"]
    assert pooled["pooled"]["steps"][0]["point"] == pytest.approx(step)
    assert pooled["pooled"]["rise"]["n_runs"] == 2 and "pooled over 2 checkpoints" in stdout


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (("--policy", "expert", "--rtg-targets", 2, 4), "not the expert policy"),
        (("--policy", "x.ckpt", "--rtg-targets", 4, 2), "must be finite and increasing"),
        (
            ("--policy", "x.ckpt", "--rtg-targets", 2, "--target-return", 4),
            "--target-return and --rtg-targets both set the return-to-go",
        ),
        (("--policy", "x.ckpt", "y.ckpt"), "only --rtg-targets pools the curves of several"),
    ],
    ids=["reference-policy", "decreasing", "both-returns", "several-policies"],
)
def test_evaluate_rtg_targets_refuses_bad_arguments_in_one_line(
    arguments, message, tiny_dataset, capsys
):
    # x.ckpt does not exist: each is refused before a checkpoint is read
    code, _, errors = run(capsys, "evaluate", "--dataset", tiny_dataset, *arguments)
    assert code == 2 and len(errors) == 1 and message in errors[0]


@pytest.mark.parametrize(
    ("overrides", "sizes"),
    [
        ((), {"rgb": 16, "depth": 16}),
        (("--model.init_args.observation.depth.image_size", "24"), {"rgb": 16, "depth": 24}),
        (("--model.init_args.observation.fuse_rgbd", "true"), {"rgb": 16, "depth": 16}),
        (("--model.init_args.observation.rgb", "null"), {"depth": 16}),
        (("--model.init_args.observation.rgb.backbone", "cached:detector"), {"depth": 16}),
    ],
    ids=["both", "own-sizes", "fused", "no-rgb", "cached-rgb"],
)
def test_the_data_module_stores_views_at_the_models_input_sizes(overrides, sizes, tiny_dataset):
    base = ["--config", "configs/experiment/tiny.yaml", "--data.dataset", str(tiny_dataset)]
    cli = build_cli([*base, "--trainer.fast_dev_run", "true", *overrides])  # no MLflow run
    assert cli.model.view_sizes == sizes and cli.datamodule.view_sizes == sizes


def test_offline_ckpt_is_the_model_that_left_the_offline_stage(trained):
    offline = torch.load(
        trained.checkpoints / "offline.ckpt", map_location="cpu", weights_only=False
    )
    last = torch.load(trained.checkpoints / "last.ckpt", map_location="cpu", weights_only=False)
    # tiny.yaml: one offline epoch (epoch 0), saved before the first rollout.
    assert offline["epoch"] == 0 and last["epoch"] == 2
    (online_state,) = [v for k, v in offline["callbacks"].items() if "OnlineFinetuning" in k]
    assert online_state == {"episodes_done": 0}
    assert offline["activeview"]["observation"] == last["activeview"]["observation"]
    weights = [name for name in offline["state_dict"] if name.endswith("weight")]
    assert any(
        not torch.equal(offline["state_dict"][name], last["state_dict"][name]) for name in weights
    )


def test_the_fit_reports_both_protocols_on_the_same_number_of_episodes(trained, tiny_dataset):
    reports = trained.reports
    assert set(reports) == {"test", "test_offline", "train_heldout", "train_heldout_offline"}
    assert reports["test"] == trained.report
    heldout = reports["train_heldout"]
    assert heldout.split == "train-heldout" and heldout.heldout_fraction == 0.2
    assert heldout.overall.episodes == trained.report.overall.episodes == 20
    bank = load_bank(tiny_dataset, splits=["train"], images=False)
    assert heldout.episodes_available == select_episodes(bank, split="train-heldout").size
    logged = json.loads(trained.artifact("evaluation/train_heldout.json").read_text())
    assert logged == json.loads(json.dumps(heldout.to_json()))
    assert trained.run.metrics["train_heldout/reward_mean"] == pytest.approx(
        heldout.overall.reward_mean
    )


def test_evaluate_on_train_heldout_reproduces_the_fit_report(
    trained, tiny_dataset, capsys, tmp_path
):
    out = tmp_path / "heldout.json"
    best = trained.checkpoints / trained.report.checkpoint
    argv = ["--dataset", tiny_dataset, "--split", "train-heldout", "--episodes", 20]
    code, stdout, errors = run(capsys, "evaluate", *argv, "--policy", best, "--json", out)
    assert code == 0, errors
    assert "split train-heldout" in stdout
    expected = dataclasses.replace(trained.reports["train_heldout"], checkpoint=None).to_json()
    assert json.loads(out.read_text()) == json.loads(json.dumps(expected))


# --- Checkpoints that do not fit ----------------------------------------------------------------


def edited_copy(path: Path, out: Path, **meta) -> Path:
    checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    checkpoint["activeview"] = {**checkpoint["activeview"], **meta}
    torch.save(checkpoint, out)
    return out


def test_a_checkpoint_of_another_world_is_refused_for_resume(
    trained, tiny_dataset, capsys, tmp_path, no_dataset_load, tiny_args
):
    other = edited_copy(
        trained.checkpoints / "last.ckpt", tmp_path / "other.ckpt", world_hash="0" * 16
    )
    root = tmp_path / "mlruns"
    code, _, errors = run(capsys, "fit", *tiny_args(tiny_dataset, root), "--ckpt_path", other)
    assert code == 2 and len(errors) == 1
    assert errors[0].startswith(f"error: checkpoint {other} was trained on another world")
    assert not root.exists()


@pytest.fixture(scope="module")
def other_seed_world(tmp_path_factory) -> Path:
    """The tiny world's camera, detector and categories with another seed and fewer plans
    (one test plan per category): a compatible world for a transfer test."""
    from activeview.data.build import build_dataset
    from activeview.world.config import load_world_config

    config = load_world_config("configs/world/tiny.yaml")
    config = dataclasses.replace(
        config, seed=1, splits=dataclasses.replace(config.splits, train=0, val=0)
    )
    out = tmp_path_factory.mktemp("transfer") / "dataset"
    build_dataset(config, out, workers=2, progress=False)
    return out


def test_a_checkpoint_evaluates_on_a_compatible_world_as_a_transfer_test(
    trained, tiny_dataset, other_seed_world, capsys, tmp_path
):
    out = tmp_path / "transfer.json"
    best = trained.checkpoints / trained.report.checkpoint
    argv = ["--dataset", other_seed_world, "--policy", best, "--episodes", 20, "--json", out]
    code, stdout, errors = run(capsys, "evaluate", *argv)
    assert code == 0, errors
    report = json.loads(out.read_text())
    own, other = (
        json.loads((d / "manifest.json").read_text()) for d in (tiny_dataset, other_seed_world)
    )
    assert own["world_hash"] != other["world_hash"]
    assert report["transfer"]["checkpoint_world"] == {
        "world_hash": own["world_hash"],
        "dataset": str(tiny_dataset),
        "seed": 0,
        "splits": {"test": 1, "train": 1, "val": 1},
    }
    assert report["transfer"]["world"] == {
        "world_hash": other["world_hash"],
        "dataset": str(other_seed_world),
        "seed": 1,
        "splits": {"test": 1, "train": 0, "val": 0},
    }
    assert report["overall"]["episodes"] == 20 and set(report["categories"]) == {
        "bathroom",
        "kitchen",
    }
    assert f"transfer test from world {own['world_hash']}" in stdout
    # On its own world the report records no transfer.
    code, _, _ = run(
        capsys,
        "evaluate",
        "--dataset",
        tiny_dataset,
        "--policy",
        best,
        "--episodes",
        4,
        "--json",
        out,
    )
    assert code == 0 and "transfer" not in json.loads(out.read_text())


def edited_world(dataset: Path, out: Path, edit) -> Path:
    """A dataset directory holding only ``dataset``'s manifest, edited by ``edit(manifest)``:
    enough for the checks made before any plan is read."""
    from activeview.utils.config import from_mapping
    from activeview.world.config import WorldConfig

    manifest = json.loads((dataset / "manifest.json").read_text())
    edit(manifest)
    manifest["world_hash"] = from_mapping(WorldConfig, manifest["world"], "world").scene_hash()
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps(manifest))
    return out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda m: m["world"]["camera"].update(resolution=64),
            "camera.resolution differs (checkpoint 96, dataset 64)",
        ),
        (
            lambda m: m["world"].update(categories=["kitchen"]),
            "categories differ (checkpoint trained on bathroom, kitchen, dataset holds kitchen)",
        ),
        (
            lambda m: m.update(detector_checksum="0" * 64),
            "detector.checksum differs",
        ),
    ],
)
def test_an_incompatible_world_is_refused_naming_the_field(
    trained, tiny_dataset, capsys, tmp_path, edit, message
):
    world = edited_world(tiny_dataset, tmp_path / "world", edit)
    best = trained.checkpoints / trained.report.checkpoint
    code, _, errors = run(capsys, "evaluate", "--dataset", world, "--policy", best)
    assert code == 2 and len(errors) == 1
    assert errors[0].startswith(f"error: checkpoint {best} cannot be evaluated on {world}: ")
    assert message in errors[0]


def test_resuming_with_another_observation_set_is_refused(
    trained, tiny_dataset, capsys, tmp_path, no_dataset_load, tiny_args
):
    root = tmp_path / "mlruns"
    last = trained.checkpoints / "last.ckpt"
    code, _, errors = run(
        capsys,
        "fit",
        *tiny_args(tiny_dataset, root),
        "--ckpt_path",
        last,
        "--model.init_args.observation.rgb",
        "null",
    )
    assert code == 2 and len(errors) == 1
    assert "uses observations rgb+depth+target+class, this config depth+target+class" in errors[0]
    assert not root.exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [(None, "does not exist"), (b"not a checkpoint", "is not readable")],
    ids=["missing", "corrupt"],
)
def test_a_missing_or_corrupt_checkpoint_is_one_line(
    content, message, tiny_dataset, capsys, tmp_path, no_dataset_load, tiny_args
):
    path = tmp_path / "last.ckpt"
    if content is not None:
        path.write_bytes(content)
    root = tmp_path / "mlruns"
    for argv in (
        ("fit", *tiny_args(tiny_dataset, root), "--ckpt_path", path),
        ("evaluate", "--dataset", tiny_dataset, "--policy", path),
    ):
        code, _, errors = run(capsys, *argv)
        assert code == 2 and len(errors) == 1
        assert errors[0].startswith(f"error: checkpoint {path} {message}")
    assert not root.exists()


# --- Config errors: one line naming the key, before any work ------------------------------------


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            ["--model.init_args.observation.rgb.backbone", "not_a_model"],
            "model.init_args.observation.rgb: unknown image backbone 'not_a_model'",
        ),
        (
            [
                *("--model.init_args.observation.rgb", "null"),
                *("--model.init_args.observation.depth", "null"),
                *("--model.init_args.observation.target", "null"),
            ],
            "no observation encoder enabled: set at least one of observation.rgb",
        ),
        (["--model.init_args.dt.context", "11"], "set model.dt.context <= horizon"),
        (["--model.init_args.entropy_weight", "-1"], "model.entropy_weight (lambda) must be >= 0"),
        (["--data.buffer_size", "4"], "data.buffer_size (N=4) is smaller than data.batch_size"),
        (["--data.not_a_key", "1"], "unrecognized arguments: --data.not_a_key"),
        (["--model.init_args.not_a_key", "1"], "model: Option 'not_a_key' is not accepted"),
        (["--data.context", "5"], 'Linked "data.context" must be given via "model"'),
        (["--trainer.max_epochs", "2"], "trainer.max_epochs=2 ends before the online stage"),
        (["--online.max_episodes", "100"], "need trainer.max_epochs >= 26"),
        (["--online.start_epoch", "0"], "online.start_epoch must be >= 1"),
        (["--evaluation.split", "nope"], "evaluation.split must be one of"),
    ],
    ids=[
        "backbone",
        "no-encoder",
        "context",
        "lambda",
        "buffer",
        "unknown-data-key",
        "unknown-model-key",
        "linked-key",
        "max-epochs",
        "budget",
        "start-epoch",
        "split",
    ],
)
def test_a_config_error_is_one_line_naming_the_key(
    overrides, message, tiny_dataset, capsys, tmp_path, no_dataset_load, tiny_args
):
    root = tmp_path / "mlruns"
    code, _, errors = run(capsys, "fit", *tiny_args(tiny_dataset, root), *overrides)
    assert code == 2
    assert len(errors) == 1 and errors[0].startswith("error: "), errors
    assert message in errors[0]
    assert not root.exists()


def test_an_unknown_key_in_the_yaml_is_named(tiny_dataset, capsys, tmp_path, no_dataset_load):
    config = yaml.safe_load((REPO / "configs" / "experiment" / "tiny.yaml").read_text())
    config["data"]["not_a_key"] = 1
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    root = tmp_path / "mlruns"
    code, _, errors = run(
        capsys, "fit", "--config", path, "--data.dataset", tiny_dataset, "--tracking.root", root
    )
    assert code == 2 and len(errors) == 1
    assert "does not accept option 'not_a_key'" in errors[0]
    assert not root.exists()


def test_a_missing_dataset_fails_before_a_run_is_recorded(capsys, tmp_path, tiny_args):
    root = tmp_path / "mlruns"
    code, _, errors = run(capsys, "fit", *tiny_args(tmp_path / "nowhere", root))
    assert code == 2 and len(errors) == 1
    assert f"dataset directory {tmp_path / 'nowhere'} does not exist" in errors[0]
    assert not root.exists()


def test_an_unreachable_tracking_server_fails_fast_naming_it(
    tiny_dataset, capsys, tmp_path, monkeypatch, no_dataset_load, tiny_args
):
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # free once closed: nothing listens there
    uri = f"http://127.0.0.1:{port}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    started = time.perf_counter()
    code, _, errors = run(capsys, "fit", *tiny_args(tiny_dataset, tmp_path / "mlruns"))
    assert time.perf_counter() - started < 10
    assert code == 2 and len(errors) == 1
    assert errors[0].startswith(f"error: MLflow tracking server {uri} is unreachable")


def test_no_heldout_start_with_the_heldout_evaluation_on_is_refused_before_training(
    tiny_dataset, capsys, tmp_path, tiny_args
):
    argv = [*tiny_args(tiny_dataset, tmp_path / "mlruns"), "--data.heldout_fraction", "0"]
    code, _, errors = run(capsys, "fit", *argv)
    assert code == 2 and len(errors) == 1
    assert "data.heldout_fraction 0.0 holds out no start pose" in errors[0]
    assert "set evaluation.heldout false" in errors[0]
    assert not (tmp_path / "mlruns" / "checkpoints").exists()
