"""OS errors, bad config files and misspelt options: one line naming the path and the fix."""

import errno
import os
from pathlib import Path

import pytest

from activeview.cli.main import main


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_line(code: int, err: str, *parts: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    for part in parts:
        assert part in err, err


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "taken"
    path.write_text("not a directory\n")
    return path


def test_dataset_build_where_a_file_stands(capsys, a_file):
    world = "configs/world/tiny.yaml"
    code, _, err = run(capsys, "dataset", "build", "--world", world, "--out", a_file)
    assert_one_line(code, err, str(a_file), "a file stands where a directory is needed")
    code, _, err = run(capsys, "dataset", "build", "--world", world, "--out", a_file / "sub")
    assert_one_line(code, err, str(a_file), "a file stands where a directory is needed")
    assert a_file.read_text() == "not a directory\n"


def test_quickstart_where_a_file_stands_fails_before_any_work(capsys, a_file, tiny_dataset):
    world = "configs/world/tiny.yaml"
    args = ["quickstart", "--world", world, "--data", tiny_dataset, "--out", a_file / "report"]
    code, out, err = run(capsys, *args)
    assert_one_line(code, err, str(a_file), "a file stands where a directory is needed")
    assert out == ""


def test_evaluate_json_and_plot_out_where_a_file_or_directory_stands(
    capsys, a_file, tiny_dataset, tmp_path
):
    evaluate = ["evaluate", "--dataset", tiny_dataset, "--policy", "random", "--episodes", 5]
    code, _, err = run(capsys, *evaluate, "--json", a_file / "report.json")
    assert_one_line(code, err, str(a_file), "a file stands where a directory is needed")
    code, _, err = run(capsys, *evaluate, "--json", tmp_path)
    assert_one_line(code, err, "a directory stands where a file is needed")
    assert not list(tmp_path.glob("*.partial"))
    plot = ["plot", "reward-map", "--dataset", tiny_dataset, "--plan", "kitchen/test-000"]
    code, _, err = run(capsys, *plot, "--out", a_file / "map.png")
    assert_one_line(code, err, str(a_file), "a file stands where a directory is needed")


def test_plot_reward_map_slot_out_of_range(capsys, tiny_dataset, tmp_path):
    plot = ["plot", "reward-map", "--dataset", tiny_dataset, "--plan", "kitchen/test-000"]
    code, _, err = run(capsys, *plot, "--slot", 99, "--out", tmp_path / "map.png")
    assert_one_line(code, err, "--slot 99 is out of range", "kitchen/test-000 has target slots 0..")


@pytest.mark.parametrize(
    ("number", "fix"),
    [
        (errno.ENOSPC, "no space left on its device: free some space"),
        (errno.EROFS, "read-only file system: choose a writable place"),
        (errno.EACCES, "permission denied: choose a writable place"),
    ],
)
def test_an_unwritable_place_is_one_line_with_the_fix(capsys, tmp_path, monkeypatch, number, fix):
    def refuse(self, *args, **kwargs):
        raise OSError(number, os.strerror(number), str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    world = "configs/world/tiny.yaml"
    out = tmp_path / "dataset"
    code, _, err = run(capsys, "dataset", "build", "--world", world, "--out", out)
    assert_one_line(code, err, str(out), fix)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (bytes(range(256)), "is not a text file: pass a YAML file"),
        (b"name: x\ncategories: [bathroom\n", "is not valid YAML: "),
        (b"- bathroom\n- kitchen\n", "must hold a mapping of keys to values"),
    ],
)
def test_a_config_file_that_is_binary_or_not_yaml(capsys, tmp_path, content, message):
    config = tmp_path / "world.yaml"
    config.write_bytes(content)
    code, _, err = run(capsys, "dataset", "build", "--world", config, "--out", tmp_path / "d")
    assert_one_line(code, err, f"config file {config}", message)
    if "valid YAML" in message:
        assert "at line 3, column 1: fix the syntax there" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "--dataset", "d", "--policy", "expert", "--episode", "5"],
        ["dataset", "build", "--wor", "configs/world/tiny.yaml", "--out", "d"],
        ["dataset", "info", "d", "--js"],
        ["plot", "reward-map", "--dataset", "d", "--plan", "kitchen/test-000", "--ou", "x.png"],
        ["reproduce", "--preset", "smoke", "--out", "r", "--dry"],
        ["detector", "evaluate", "--view", "10"],
    ],
)
def test_option_names_must_be_exact(capsys, argv):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments" in err or "required" in err


def test_fit_refuses_a_prefix_of_an_option(capsys, tmp_path, tiny_dataset):
    args = ["fit", "--config", "configs/experiment/tiny.yaml", "--data.dataset", tiny_dataset]
    code, _, err = run(capsys, *args, "--tracking.root", tmp_path, "--trainer.max_epoch", 2)
    assert_one_line(code, err, "unrecognized arguments: --trainer.max_epoch")
    assert not list(tmp_path.iterdir())


def test_fit_refuses_teacher_labels_without_a_teacher_at_once(capsys, tmp_path, tiny_dataset):
    """The online stage's weight alone fails at once, not after the offline stage."""
    args = ["fit", "--config", "configs/experiment/tiny.yaml", "--data.dataset", tiny_dataset]
    args += ["--model.init_args.online_teacher_weight", 1.0]
    code, _, err = run(capsys, *args, "--tracking.root", tmp_path)
    assert_one_line(code, err, "data.teacher is null: set data.teacher: oracle")
    assert not list(tmp_path.iterdir())
