"""`activeview reproduce` end to end on the tiny world: tables, resume, a crashed run."""

from __future__ import annotations

import csv
from pathlib import Path

import yaml

from activeview.cli.main import main
from activeview.tracking import find_runs

REPO = Path(__file__).resolve().parents[2]
STEMS = ("table1", "table2", "figure3", "iqm", "paper_comparison")


def reproduce(capsys, *argv) -> tuple[int, str, str]:
    code = main(["reproduce", *(str(arg) for arg in argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def store(root: Path) -> str:
    return f"sqlite:///{root / 'mlflow.db'}"


def test_the_tiny_preset_yields_complete_tables_and_resumes(
    tiny_dataset, mlflow_root, tmp_path, capsys
):
    out = tmp_path / "reports" / "tiny"
    argv = ("--preset", "tiny", "--out", out, "--dataset", tiny_dataset)
    code, stdout, stderr = reproduce(capsys, *argv, "--tracking-root", mlflow_root)
    assert code == 0, stderr
    assert "5 runs planned" in stdout and "0 finished before, 5 to run" in stdout
    for stem in STEMS:
        for suffix in (".md", ".csv", ".png"):
            assert (out / f"{stem}{suffix}").is_file(), f"{stem}{suffix}"

    table1 = (out / "table1.md").read_text()
    for name in ("Random", "Expert", "Oracle", "DT-Online-Expert"):
        assert f"| {name} |" in table1
    tables = (out / "tables.md").read_text()
    assert "missing runs" not in tables and "| missing" not in tables
    table2 = list(csv.DictReader((out / "table2.csv").open()))
    assert {row["variant"] for row in table2} == {"rgb+depth", "without-both"}
    assert all(row["seeds"] == "1" for row in table2)
    iqm = {row["method"]: row for row in csv.DictReader((out / "iqm.csv").open())}
    assert float(iqm["random"]["low"]) <= float(iqm["random"]["point"])

    runs = find_runs(store(mlflow_root), "reproduce-tiny")
    assert len(runs) == 5 and all(run.status == "FINISHED" for run in runs)
    assert {
        run.tags["observation"] for run in runs if run.tags["method"] == "dt-online-expert"
    } == {
        "rgb+depth+target+class",
        "target+class",
    }
    reference = next(run for run in runs if run.tags["method"] == "random")
    assert reference.tags["category"] == "kitchen" and reference.tags["seed"] == "0"
    assert "evaluation/test.json" in reference.artifacts
    assert "test/reward_mean" in reference.metrics

    # A second invocation finds every run finished: nothing runs, the tables are rewritten.
    code, stdout, _ = reproduce(capsys, *argv, "--tracking-root", mlflow_root)
    assert code == 0
    assert "5 finished before, 0 to run" in stdout
    assert len(find_runs(store(mlflow_root), "reproduce-tiny")) == 5
    assert (out / "table1.md").read_text() == table1


def test_the_tiny_preset_runs_as_a_submitit_job_array(tiny_dataset, mlflow_root, tmp_path, capsys):
    out = tmp_path / "reports"
    code, stdout, stderr = reproduce(
        capsys,
        *("--preset", "tiny", "--out", out, "--dataset", tiny_dataset),
        *("--tracking-root", mlflow_root, "--launcher", "submitit"),
        *("--slurm-executor", "local", "--slurm-cpus-per-task", "1"),
    )
    assert code == 0, stderr
    assert "with a submitit job array on local processes" in stdout
    runs = find_runs(store(mlflow_root), "reproduce-tiny")
    assert len(runs) == 5 and all(run.status == "FINISHED" for run in runs)
    tables = (out / "tables.md").read_text()
    assert "missing runs" not in tables and "| missing" not in tables
    # Each fit ran as a job of one array: submitit's files, one result per fit.
    assert len(list((out / "submitit").glob("*_result.pkl"))) == 2
    assert all(row["this_run"] == "finished" for row in csv.DictReader((out / "runs.csv").open()))


def test_slurm_with_the_embedded_store_fails_before_any_run(
    tiny_dataset, mlflow_root, tmp_path, capsys
):
    code, _, stderr = reproduce(
        capsys,
        *("--preset", "tiny", "--out", tmp_path / "out", "--dataset", tiny_dataset),
        *("--tracking-root", mlflow_root, "--launcher", "submitit"),
    )
    assert code == 2
    assert stderr.startswith("error: --launcher submitit runs fits on other nodes")
    assert len(stderr.strip().splitlines()) == 1 and "MLFLOW_TRACKING_URI=http://" in stderr
    assert find_runs(store(mlflow_root), "reproduce-tiny") == []


def test_a_crashed_run_is_missing_from_the_tables_and_fails_the_command(
    tiny_dataset, mlflow_root, tmp_path, capsys
):
    preset = tmp_path / "crash.yaml"
    content = yaml.safe_load((REPO / "configs" / "reproduce" / "tiny.yaml").read_text())
    content.pop("ablation")
    content |= {
        "methods": ["random", "expert", "dt-online-expert"],
        "configs": {"dt-online-expert": str(REPO / "configs" / "experiment" / "tiny.yaml")},
        "overrides": {"dt-online-expert": {"data.buffer_size": 4}},  # refused by fit at once
    }
    preset.write_text(yaml.safe_dump(content))
    out = tmp_path / "out"
    code, _, stderr = reproduce(
        capsys,
        *("--preset", preset, "--out", out, "--dataset", tiny_dataset),
        *("--tracking-root", mlflow_root),
    )
    assert code == 1
    lines = stderr.strip().splitlines()
    assert lines[0] == "error: 1 of 3 runs are missing from the tables:"
    assert "DT-Online-Expert kitchen seed 0" in lines[1]
    assert "data.buffer_size (N=4) is smaller than data.batch_size" in lines[1]
    table1 = (out / "table1.md").read_text()
    assert "| DT-Online-Expert | missing | missing | missing |" in table1
    assert "missing runs (1 of 3)" in table1
    assert "| Random | " in table1 and "| Random | missing" not in table1
    assert "missing" in (out / "paper_comparison.md").read_text()


def test_offline_rows_from_online_fits_are_their_offline_stage_and_resume(
    tiny_dataset, mlflow_root, tmp_path, capsys
):
    tiny = yaml.safe_load((REPO / "configs" / "experiment" / "tiny.yaml").read_text())
    offline = tiny | {
        "online": None,
        "trainer": tiny["trainer"] | {"max_epochs": tiny["online"]["start_epoch"]},
    }
    offline["model"]["init_args"] = tiny["model"]["init_args"] | {"method": "dt-offline"}
    (tmp_path / "dt_offline.yaml").write_text(yaml.safe_dump(offline))
    content = yaml.safe_load((REPO / "configs" / "reproduce" / "tiny.yaml").read_text())
    content.pop("ablation")
    content |= {
        "methods": ["random", "dt-offline", "dt-online-expert"],
        "configs": content["configs"] | {"dt-offline": str(tmp_path / "dt_offline.yaml")},
        "offline_from_online": True,
    }
    preset = tmp_path / "offline_stage.yaml"
    preset.write_text(yaml.safe_dump(content))
    out = tmp_path / "out"
    argv = ("--preset", preset, "--out", out, "--dataset", tiny_dataset)
    code, stdout, stderr = reproduce(capsys, *argv, "--tracking-root", mlflow_root)
    assert code == 0, stderr
    runs = {run.tags["method"]: run for run in find_runs(store(mlflow_root), "reproduce-tiny")}
    assert set(runs) == {"random", "dt-offline", "dt-online-expert"}
    derived, source = runs["dt-offline"], runs["dt-online-expert"]
    assert derived.status == "FINISHED" and derived.tags["derived_from"] == source.run_id
    assert derived.params["stage"] == "offline_best"
    for split in ("test", "train_heldout"):
        for metric in ("reward_mean", "failure_rate"):
            key = f"{split}/{metric}"
            assert derived.metrics[key] == source.metrics[f"{split}_offline_best/{metric}"]
    assert "| DT-Offline |" in (out / "table1.md").read_text()
    listed = {row["method"]: row for row in csv.DictReader((out / "runs.csv").open())}
    assert listed["dt-offline"]["in_tables"] == "True"

    code, stdout, _ = reproduce(capsys, *argv, "--tracking-root", mlflow_root)
    assert code == 0 and "3 finished before, 0 to run" in stdout
