import json
import re

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from activeview.cli.main import main
from activeview.envs import ENV_ID
from activeview.tracking import find_runs

METRICS = {
    "reward_mean",
    "reward_std",
    "recall",
    "precision",
    "failure_rate",
    "episodes",
    "histogram",
}


def run(capsys, *argv):
    code = main(list(map(str, argv)))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_dataset_info_json_and_verify(capsys, tiny_dataset):
    code, out, _ = run(capsys, "dataset", "info", tiny_dataset, "--json")
    info = json.loads(out)
    assert code == 0 and info["complete"] and info["world"] == "tiny"
    assert set(info["categories"]) == {"bathroom", "kitchen"}
    assert info["categories"]["kitchen"]["test"]["plans"] == 1
    code, out, _ = run(capsys, "dataset", "verify", tiny_dataset)
    assert code == 0 and out.strip().endswith("OK")


def test_evaluate_on_train_heldout_draws_the_held_out_training_starts(
    capsys, tiny_dataset, tmp_path
):
    out = tmp_path / "heldout.json"
    argv = ["evaluate", "--dataset", tiny_dataset, "--policy", "expert", "--episodes", 10]
    code, stdout, _ = run(capsys, *argv, "--split", "train-heldout", "--json", out)
    assert code == 0 and "split train-heldout" in stdout
    report = json.loads(out.read_text())
    assert report["split"] == "train-heldout" and report["heldout_fraction"] == 0.2
    assert report["episodes_available"] == 31  # of the tiny world's 121 training episodes
    code, _, _ = run(capsys, *argv, "--split", "train", "--heldout-fraction", "0.5", "--json", out)
    assert code == 0 and json.loads(out.read_text())["episodes_available"] < 121 - 31


def test_evaluate_writes_the_report_and_the_oracle_bounds_the_others(
    capsys, tiny_dataset, tmp_path
):
    reports = {}
    for policy in ("random", "expert", "oracle"):
        path = tmp_path / f"{policy}.json"
        code, out, _ = run(
            capsys,
            "evaluate",
            "--dataset",
            tiny_dataset,
            "--policy",
            policy,
            "--split",
            "test",
            "--episodes",
            200,
            "--seed",
            3,
            "--json",
            path,
        )
        assert code == 0 and "overall" in out
        reports[policy] = json.loads(path.read_text())
    for report in reports.values():
        assert report["split"] == "test" and set(report["categories"]) == {"bathroom", "kitchen"}
        assert set(report["overall"]) >= METRICS
        assert report["overall"]["episodes"] == 200
        assert sum(report["overall"]["histogram"]["counts"]) == 200
    oracle = reports["oracle"]["overall"]["reward_mean"]
    assert oracle > 0
    assert oracle >= reports["expert"]["overall"]["reward_mean"]
    assert oracle >= reports["random"]["overall"]["reward_mean"]


def test_gymnasium_make_with_a_dataset_directory_passes_check_env(tiny_dataset):
    env = gymnasium.make(ENV_ID, dataset=str(tiny_dataset), category="kitchen", split="test")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs["rgb"].shape == (96, 96, 3) and obs["depth"].shape == (96, 96, 1)
    assert "pose" in info
    with pytest.raises(ValueError, match="action"):
        env.step(7)


def test_plots_write_pngs(capsys, tiny_dataset, tmp_path):
    strip, heat = tmp_path / "strip.png", tmp_path / "map.png"
    assert run(capsys, "plot", "episode", "--dataset", tiny_dataset, "--out", strip)[0] == 0
    assert (
        run(
            capsys,
            "plot",
            "reward-map",
            "--dataset",
            tiny_dataset,
            "--plan",
            "kitchen/test-000",
            "--slot",
            0,
            "--out",
            heat,
        )[0]
        == 0
    )
    for path in (strip, heat):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--dataset", "{missing}", "--policy", "expert"], "does not exist: build it"),
        (["evaluate", "--dataset", "{data}", "--policy", "greedy"], "unknown policy 'greedy'"),
        (
            ["evaluate", "--dataset", "{data}", "--policy", "expert", "--category", "bedroom"],
            "unknown category 'bedroom'",
        ),
        (["dataset", "build", "--world", "{missing}.yaml", "--out", "{missing}"], "does not exist"),
        (
            ["plot", "reward-map", "--dataset", "{data}", "--plan", "attic/x-0", "--out", "x.png"],
            "expected <category>/<split>-<index>",
        ),
        (
            ["evaluate", "--dataset", "{data}", "--policy", "expert", "--episodes", "0"],
            "the number of episodes must be at least 1",
        ),
        (
            ["evaluate", "--dataset", "{data}", "--policy", "expert", "--horizon", "0"],
            "horizon must be at least 1 step",
        ),
    ],
)
def test_bad_input_is_one_line_naming_the_fix(capsys, tiny_dataset, tmp_path, argv, message):
    argv = [a.format(missing=tmp_path / "missing", data=tiny_dataset) for a in argv]
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err


def test_a_bug_keeps_its_traceback_instead_of_a_one_line_message(monkeypatch):
    from activeview.cli import evaluate

    def broken(args):
        raise ValueError("an internal shape mismatch")

    monkeypatch.setattr(evaluate, "evaluate_command", broken)
    with pytest.raises(ValueError, match="an internal shape mismatch"):
        main(["evaluate", "--dataset", "x", "--policy", "expert"])


def test_oracle_is_at_least_every_other_policy_on_every_episode(tiny_dataset):
    from activeview.data import load_bank
    from activeview.envs import BatchedEnv, select_episodes
    from activeview.evaluation.rollout import rollout
    from activeview.policies import make_policy

    bank = load_bank(tiny_dataset, splits=["test"], images=False)
    ids = select_episodes(bank, split="test")
    returns = {}
    for name in ("random", "expert", "oracle"):
        env = BatchedEnv(bank, images=False)
        records = rollout(make_policy(name), env, ids, np.random.SeedSequence(0))
        returns[name] = records.reward.sum(axis=1)
    assert (returns["oracle"] >= returns["expert"] - 1e-5).all()
    assert (returns["oracle"] >= returns["random"] - 1e-5).all()


def test_quickstart_reuses_a_built_world_and_writes_the_results(
    capsys, tiny_dataset, tmp_path, mlflow_root
):
    out = tmp_path / "report"
    code, stdout, _ = run(
        capsys,
        "quickstart",
        "--world",
        "configs/world/tiny.yaml",
        "--data",
        tiny_dataset,
        "--out",
        out,
        "--episodes",
        50,
        "--experiment",
        "configs/experiment/tiny.yaml",
        "--tracking-root",
        mlflow_root,
    )
    protocols = json.loads((out / "results.json").read_text())
    assert code == 0
    assert list(protocols) == ["test", "train-heldout"]
    # Every policy is evaluated on the same seeded draw of each protocol's episodes.
    for protocol, available in (("test", 122), ("train-heldout", 31)):
        results = protocols[protocol]
        assert list(results) == ["random", "expert", "oracle", "dt-offline", "dt-online-expert"]
        assert [r["policy"] for r in results.values()] == list(results)
        assert all(r["split"] == protocol for r in results.values())
        assert all(r["overall"]["episodes"] == 50 for r in results.values())
        assert {(r["seed"], r["episodes_available"]) for r in results.values()} == {(0, available)}
        summary = stdout[stdout.index(f"protocol {protocol} (") :]
        assert all(name in summary for name in results)
        random_row = next(line for line in summary.splitlines() if line.startswith("random "))
        # x Expert with its bootstrap interval, then the same ratio paired on the episodes
        independent, paired = re.findall(r"(\d+\.\d+) \[(\d+\.\d+), (\d+\.\d+)\]", random_row)
        for point, low, high in (map(float, interval) for interval in (independent, paired)):
            assert low <= point <= high and low < high
        assert independent[0] == paired[0]
    for name in ("reward_histograms.png", "reward_histograms_train_heldout.png"):
        assert (out / name).is_file()
    for name in ("expert_episode.png", "reward_map.png"):
        assert (out / name).is_file()
    (record,) = find_runs(f"sqlite:///{mlflow_root / 'mlflow.db'}", "tiny")
    for protocol, key in (("test", "test"), ("train-heldout", "train_heldout")):
        assert record.metrics[f"{key}/reward_mean"] == pytest.approx(
            protocols[protocol]["dt-online-expert"]["overall"]["reward_mean"]
        )
    code, _, err = run(
        capsys,
        "quickstart",
        "--world",
        "configs/world/quickstart.yaml",
        "--data",
        tiny_dataset,
        "--out",
        out,
    )
    assert code == 2 and "another world config" in err
