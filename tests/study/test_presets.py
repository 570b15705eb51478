"""Reproduction presets: validation up front (one-line errors) and the runs they plan."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import yaml

from activeview.data.storage import MANIFEST, SCHEMA_VERSION
from activeview.study.paper import LEARNED_METHODS, METHOD_NAMES
from activeview.study.presets import (
    OFFLINE_STAGE_OF,
    gradient_updates,
    load_preset,
    observation_tag,
    plan_runs,
)
from activeview.study.reproduce import execute, reference_or_fit_hash
from activeview.utils.errors import UserError

REPO = Path(__file__).resolve().parents[2]
TINY_CONFIG = REPO / "configs" / "experiment" / "tiny.yaml"


@pytest.fixture
def dataset(tmp_path) -> Path:
    """A dataset folder with only its manifest: presets read no more of it."""
    root = tmp_path / "data" / "world"
    root.mkdir(parents=True)
    world = {"categories": ["bathroom", "bedroom", "kitchen", "living_room"]}
    (root / MANIFEST).write_text(json.dumps({"schema_version": SCHEMA_VERSION, "world": world}))
    return root


@pytest.fixture
def two_categories(dataset) -> Path:
    world = {"categories": ["bathroom", "kitchen"]}
    (dataset / MANIFEST).write_text(json.dumps({"schema_version": SCHEMA_VERSION, "world": world}))
    return dataset


def write(tmp_path: Path, **content) -> str:
    path = tmp_path / "preset.yaml"
    path.write_text(yaml.safe_dump(content))
    return str(path)


def tiny(dataset: Path, **changes) -> dict:
    return {
        "dataset": str(dataset),
        "methods": ["random", "dt-online-expert"],
        "categories": ["kitchen"],
        "seeds": [0, 1],
        "configs": {"dt-online-expert": str(TINY_CONFIG)},
        **changes,
    }


@pytest.mark.parametrize("name", ["smoke", "paper", "paper_cached", "tiny"])
def test_the_shipped_presets_name_every_method_of_table_one(name, dataset):
    preset = load_preset(name, {"dataset": dataset})
    assert preset.name == name
    if name != "tiny":
        assert set(preset.methods) == set(METHOD_NAMES)
    if name in ("smoke", "paper"):
        assert preset.ablation_method == "dt-online-expert" and len(preset.ablation) == 4
    assert preset.seeds == ((0, 1, 2) if name.startswith("paper") else (0,))


def test_the_cached_preset_plans_cached_runs_and_narrows_by_category_and_seed(dataset):
    preset = load_preset("paper_cached", {"dataset": dataset, "categories": ["kitchen"]})
    runs = plan_runs(preset)
    assert {run.category for run in runs} == {"kitchen"} and len(runs) == 13 * 3
    trained = [run for run in runs if run.config is not None]
    assert len(trained) == 7 * 3  # the three offline methods are online fits' offline stages
    assert {run.observation for run in trained} == {
        "cached:detector+cached:depth-grid+target+class"
    }
    assert load_preset("paper_cached", {"dataset": dataset, "seeds": [1]}).seeds == (1,)
    shared = ("--model.init_args.shared_encoder", "true")
    fused = ("--model.init_args.dt.attention_dropout", "0.0")
    pruned = ("--model.init_args.dt.prune_last_block", "true")
    cached = ("--model.init_args.dt.kv_cache", "true")
    for run in trained:
        pairs = set(zip(run.args[::2], run.args[1::2], strict=True))
        assert (shared in pairs) is ("sac" in run.method)
        is_dt = run.method.startswith("dt-")
        assert (fused in pairs) is (pruned in pairs) is (cached in pairs) is is_dt


class RecordingLauncher:
    """A launcher that runs nothing and remembers the order it was given the fits in."""

    def __init__(self) -> None:
        self.fits: list = []

    def launch(self, fits, store, logs):
        self.fits += fits
        return iter(())


def test_a_sitting_starts_the_fits_with_the_most_gradient_updates_first(dataset, tmp_path):
    preset = load_preset(
        "paper_cached",
        {
            "dataset": dataset,
            "seeds": [0],
            "categories": ["kitchen"],
            "offline_from_online": False,
            "start_first": [],
        },
    )
    fits = [run for run in plan_runs(preset) if run.config is not None]
    updates = {run.method: gradient_updates(run) for run in fits}
    assert updates["dt-online-expert"] == 115 * 50 and updates["dt-offline"] == 15 * 50
    assert updates["sac"] == 101 * 100  # the data module's default steps per epoch
    assert updates["reinforce"] == 101
    (dt,) = [run for run in fits if run.method == "dt-online-expert"]
    shortened = dataclasses.replace(dt, args=(*dt.args, "--trainer.max_epochs", "2"))
    assert gradient_updates(shortened) == 2 * 50  # the arguments win over the config
    launcher = RecordingLauncher()
    execute(fits, preset, dataset, None, tmp_path / "logs", launcher, report=lambda line: None)
    order = [gradient_updates(run) for run in launcher.fits]
    assert sorted(launcher.fits, key=lambda run: run.method) == sorted(
        fits, key=lambda run: run.method
    )
    assert order == sorted(order, reverse=True) and launcher.fits[-1].method == "reinforce"


def test_a_presets_start_first_methods_start_first_in_its_order(dataset, tmp_path):
    preset = load_preset("paper_cached", {"dataset": dataset, "categories": ["kitchen"]})
    assert preset.start_first[:2] == ("dt-online-random", "dt-online-expert")
    fits = [run for run in plan_runs(preset) if run.config is not None]
    launcher = RecordingLauncher()
    execute(fits, preset, dataset, None, tmp_path / "logs", launcher, report=lambda line: None)
    methods = [run.method for run in launcher.fits]
    listed = len(preset.start_first) * 3  # three seeds of each
    assert methods[:listed] == [m for m in preset.start_first for _ in range(3)]
    rest = launcher.fits[listed:]
    assert [gradient_updates(r) for r in rest] == sorted(
        (gradient_updates(r) for r in rest), reverse=True
    )
    with pytest.raises(
        UserError, match="start_first: 'dt-offlin' is not a trained method of this preset: use "
    ):
        load_preset("paper_cached", {"dataset": dataset, "start_first": ["dt-offlin"]})


def test_the_ordering_preset_plans_paper_cacheds_own_runs_of_its_methods(dataset):
    full = load_preset("paper_cached", {"dataset": dataset})
    ordering = load_preset("paper_cached_ordering", {"dataset": dataset})
    assert (ordering.experiment, ordering.tracking_root) == (full.experiment, full.tracking_root)
    assert set(ordering.methods) < set(full.methods)

    def hashes(preset):
        return {run.key: reference_or_fit_hash(run, preset.evaluation) for run in plan_runs(preset)}

    theirs, ours = hashes(full), hashes(ordering)
    assert len(ours) == 3 * 4 * len(ordering.methods)
    assert {key: theirs[key] for key in ours} == ours  # a finished run of one is one of the other


def pairs_of(run) -> dict[str, str]:
    return dict(zip(run.args[::2], run.args[1::2], strict=True))


def test_offline_rows_can_come_from_the_online_fits_offline_stages(dataset):
    changes = {"dataset": dataset, "seeds": [0], "categories": ["kitchen"]}
    by_method = {run.method: run for run in plan_runs(load_preset("paper_cached", changes))}
    for offline, online in OFFLINE_STAGE_OF.items():
        derived, source = by_method[offline], by_method[online]
        assert derived.config is None and not derived.is_reference and derived.source == source
        assert derived.key == (offline, "kitchen", 0, source.observation)
        assert pairs_of(source)["--evaluation.offline_best"] == "true"
    assert "--evaluation.offline_best" not in pairs_of(by_method["dt-online-random"])
    assert by_method["random"].is_reference
    separate = plan_runs(load_preset("paper_cached", changes | {"offline_from_online": False}))
    assert all(run.source is None for run in separate)
    assert all("--evaluation.offline_best" not in run.args for run in separate)
    assert {run.method for run in separate if run.config is not None} >= set(OFFLINE_STAGE_OF)


def offline_stage_preset(dataset: Path, tmp_path: Path, change: dict, **preset) -> str:
    """A preset of DT-Offline and DT-Online-Expert whose DT-Offline config is the shipped one
    with ``change`` (dotted key -> value)."""
    config = yaml.safe_load((REPO / "configs" / "experiment" / "dt_offline.yaml").read_text())
    for key, value in change.items():
        *parents, leaf = key.split(".")
        node = config
        for parent in parents:
            node = node[parent]
        node[leaf] = value
    path = tmp_path / "dt_offline.yaml"
    path.write_text(yaml.safe_dump(config))
    content = {
        "dataset": str(dataset),
        "methods": ["dt-offline", "dt-online-expert"],
        "configs": {"dt-offline": str(path)},
        "offline_from_online": True,
        **preset,
    }
    return write(tmp_path, **content)


@pytest.mark.parametrize(
    ("change", "preset", "message"),
    [
        ({"data.buffer_size": 500}, {}, r"data.buffer_size is 500 in .*dt_offline.yaml but 2000"),
        ({"trainer.max_epochs": 10}, {}, r"trains 10 epochs, but the online stage of .* epoch 15"),
        (
            {},
            {"overrides": {"dt-offline": {"data.batch_size": 8}}},
            "the same overrides for dt-offline and dt-online-expert",
        ),
        (
            {},
            {"overrides": {"all": {"trainer.max_epochs": 20}}},
            "set trainer.max_epochs, where their configs decide where the offline stage ends",
        ),
    ],
)
def test_offline_from_online_refuses_an_offline_fit_the_online_one_does_not_begin_with(
    change, preset, message, dataset, tmp_path
):
    with pytest.raises(UserError, match=message) as error:
        load_preset(offline_stage_preset(dataset, tmp_path, change, **preset))
    assert "offline_from_online: false" in str(error.value)
    load_preset(
        offline_stage_preset(dataset, tmp_path, change, **preset, offline_from_online=False)
    )


def test_the_plan_crosses_methods_categories_seeds_and_ablation_once_each(dataset, tmp_path):
    content = tiny(
        dataset,
        ablation={"method": "dt-online-expert", "variants": ["rgb+depth", "without-rgb"]},
        evaluation={"episodes": 7, "seed": 10},
        overrides={"all": {"trainer.max_epochs": 4}, "dt-online-expert": {"data.batch_size": 4}},
    )
    runs = plan_runs(load_preset(write(tmp_path, **content)))
    labels = [run.label for run in runs]
    # rgb+depth of the ablation is Table I's run: planned once
    assert labels == [
        "random-kitchen-seed0-none",
        "random-kitchen-seed1-none",
        "dt-online-expert-kitchen-seed0-rgb+depth+target+class",
        "dt-online-expert-kitchen-seed1-rgb+depth+target+class",
        "dt-online-expert-kitchen-seed0-depth+target+class",
        "dt-online-expert-kitchen-seed1-depth+target+class",
    ]
    assert runs[0].config is None
    args = runs[5].args
    # overrides first, the run's identity and evaluation last, so no override can change them
    assert args[:4] == ("--trainer.max_epochs", "4", "--data.batch_size", "4")
    assert args[4:6] == ("--model.init_args.observation.rgb", "null")
    pairs = dict(zip(args[::2], args[1::2], strict=True))
    assert pairs["--data.categories"] == json.dumps(["kitchen"])
    assert pairs["--seed_everything"] == "1"
    assert pairs["--evaluation.episodes"] == "7" and pairs["--evaluation.seed"] == "11"
    assert pairs["--data.dataset"] == str(dataset)


def test_observation_tags_follow_the_config_and_the_nulled_encoders():
    assert observation_tag(TINY_CONFIG, ()) == "rgb+depth+target+class"
    nulled = ("--model.init_args.observation.depth", "null")
    assert observation_tag(TINY_CONFIG, nulled) == "rgb+target+class"
    resized = ("--model.init_args.observation.rgb.image_size", "32")
    assert observation_tag(TINY_CONFIG, resized) == "rgb+depth+target+class"


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"not_a_key": 1}, "unknown key not_a_key: valid keys are ablation, bootstrap"),
        ({"methods": ["random", "ppo"]}, "unknown method 'ppo' in methods: use random, expert"),
        (
            {"categories": ["bedroom"]},
            "category 'bedroom' is not in dataset",
        ),
        ({"seeds": [0, 0]}, "seeds must be distinct integers >= 0, got [0, 0]"),
        ({"workers": 0}, "workers must be a positive integer"),
        (
            {"configs": {"expert": "x.yaml"}},
            "configs names 'expert', which is not a trained method",
        ),
        (
            {"configs": {"dt-online-expert": "nowhere.yaml"}},
            "the experiment config nowhere.yaml of dt-online-expert does not exist",
        ),
        (
            {"configs": {"dt-online-expert": str(REPO / "configs/experiment/dqn.yaml")}},
            "trains method 'dqn', not 'dt-online-expert'",
        ),
        ({"overrides": {"ppo": {}}}, "overrides names 'ppo': use 'all' or a trained method"),
        (
            {"overrides": {"all": {"data.dataset": "x"}}},
            "overrides.all sets data.dataset, which the preset sets",
        ),
        (
            {"ablation": {"variants": ["no-rgb"]}},
            "unknown variant 'no-rgb' in variants: use rgb+depth, without-rgb",
        ),
        (
            {"evaluation": {"episodes": 0}},
            "evaluation.episodes must be >= 1, got 0",
        ),
        ({"evaluation": {"runs": 3}}, "unknown key evaluation.runs: valid keys are episodes"),
        ({"launcher": "ray"}, "unknown launcher 'ray': use local, submitit"),
        ({"gpus": []}, "gpus must be a non-empty list of device indices"),
        ({"slurm": {"executor": "pbs"}}, "unknown executor 'pbs': use slurm, local"),
        ({"slurm": {"queue": "gpu"}}, "unknown key slurm.queue: valid keys are array_parallelism"),
    ],
    ids=[
        "key",
        "method",
        "category",
        "seeds",
        "workers",
        "configs-reference",
        "configs-missing",
        "configs-method",
        "overrides-method",
        "overrides-protocol",
        "variant",
        "episodes",
        "evaluation-key",
        "launcher",
        "gpus",
        "slurm-executor",
        "slurm-key",
    ],
)
def test_a_bad_preset_is_one_line_naming_the_thing(changes, message, two_categories, tmp_path):
    path = write(tmp_path, **tiny(two_categories, **changes))
    with pytest.raises(UserError) as error:
        load_preset(path)
    text = str(error.value)
    assert "\n" not in text
    assert text.startswith(f"preset {path}") and message in text, text


def test_command_line_slurm_settings_replace_only_the_keys_they_give(dataset, tmp_path):
    slurm = {"partition": "cpu", "time_min": 30, "setup": ["module load cuda"]}
    path = write(tmp_path, **tiny(dataset, launcher="submitit", slurm=slurm))
    preset = load_preset(path, {"slurm": {"partition": "gpu", "mem_gb": None}, "gpus": [1, 0]})
    assert preset.launcher == "submitit" and preset.gpus == (1, 0)
    assert (preset.slurm.partition, preset.slurm.time_min) == ("gpu", 30)
    assert preset.slurm.setup == ("module load cuda",) and preset.slurm.mem_gb is None
    assert load_preset(path).slurm.partition == "cpu"


def test_a_missing_dataset_names_it_and_the_build_command(tmp_path):
    missing = tmp_path / "quickstart"
    with pytest.raises(UserError) as error:
        load_preset("smoke", {"dataset": missing})
    text = str(error.value)
    assert f"dataset directory {missing} does not exist" in text
    assert "activeview dataset build --world" in text and "quickstart.yaml" in text


def test_an_unknown_preset_names_the_shipped_ones():
    shipped = "paper, paper_cached, paper_cached_ordering, smoke, tiny"
    with pytest.raises(UserError, match=rf"unknown preset 'smok': use one of {shipped}"):
        load_preset("smok")
    with pytest.raises(UserError, match=r"preset file nowhere/p.yaml does not exist"):
        load_preset("nowhere/p.yaml")


def test_every_learned_method_has_a_shipped_config(dataset):
    preset = load_preset("smoke", {"dataset": dataset})
    assert set(preset.configs) == set(LEARNED_METHODS)
    assert all(config.is_file() for config in preset.configs.values())
