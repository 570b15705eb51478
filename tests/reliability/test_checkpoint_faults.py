"""A crafted checkpoint runs no code: every loader that takes a user's file refuses it in one line.

The payload is a pickled object whose ``__reduce__`` opens (so creates) a marker file; a loader
that unpickles arbitrary objects creates it, one that loads weights only does not.
"""

from __future__ import annotations

import contextlib
import pickle
from pathlib import Path

import pytest
import torch

import activeview.cli.fit as fit_module
from activeview.cli.main import main
from activeview.training.checkpoints import META_KEY, CheckpointError, load_module

REAL_CHECKPOINT = Path(__file__).parents[1] / "fixtures" / "dt_tiny_v0.1.0.ckpt"
FORMATS = ("zip", "legacy", "pickle")


class Payload:
    """Unpickling this creates ``marker``: the stand-in for any code an attacker could run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return open, (str(self.marker), "w")


def write_checkpoint(content: dict, path: Path, form: str) -> Path:
    if form == "pickle":
        path.write_bytes(pickle.dumps(content, protocol=2))
    else:
        torch.save(content, path, _use_new_zipfile_serialization=form == "zip")
    return path


@pytest.fixture
def marker(tmp_path) -> Path:
    return tmp_path / "payload-ran"


@pytest.fixture(params=FORMATS)
def evil(request, tmp_path, marker) -> Path:
    """A checkpoint-looking file (run record included) whose pickle creates ``marker``."""
    content = {META_KEY: {"module": "activeview.algorithms.dt.X"}, "state_dict": Payload(marker)}
    return write_checkpoint(content, tmp_path / "evil.ckpt", request.param)


@pytest.fixture
def evil_real(tmp_path, marker) -> Path:
    """A real activeview checkpoint with the payload added."""
    checkpoint = torch.load(REAL_CHECKPOINT, map_location="cpu", weights_only=True)
    checkpoint["callbacks"]["extra"] = Payload(marker)
    return write_checkpoint(checkpoint, tmp_path / "evil-real.ckpt", "zip")


@pytest.mark.parametrize("form", FORMATS)
def test_the_payload_runs_when_unpickled_freely(tmp_path, marker, form) -> None:
    # Without this, the tests below could pass with a payload that never runs.
    path = write_checkpoint({"x": Payload(marker)}, tmp_path / "probe.ckpt", form)
    with contextlib.suppress(RuntimeError):  # a bare pickle then fails torch's magic number
        torch.load(path, weights_only=False)
    assert marker.exists()


def assert_refused_in_one_line(capsys, code: int, marker: Path, path: Path) -> None:
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert not marker.exists(), "the checkpoint's pickle ran"
    assert err.startswith(f"error: checkpoint {path} is not readable as weights and plain")
    assert len(err.splitlines()) == 1, err


def test_load_module_refuses_a_crafted_checkpoint(evil, marker) -> None:
    with pytest.raises(CheckpointError, match="not readable as weights and plain data"):
        load_module(evil, "0" * 16)
    assert not marker.exists()


def test_load_module_refuses_a_real_checkpoint_with_a_payload(evil_real, marker) -> None:
    with pytest.raises(CheckpointError, match="not readable as weights and plain data"):
        load_module(evil_real, "124d9941edd5b8d5")
    assert not marker.exists()


def test_evaluate_refuses_a_crafted_checkpoint(tiny_dataset, evil, marker, capsys) -> None:
    code = main(["evaluate", "--dataset", str(tiny_dataset), "--policy", str(evil)])
    assert_refused_in_one_line(capsys, code, marker, evil)


def test_evaluate_refuses_a_real_checkpoint_with_a_payload(
    tiny_dataset, evil_real, marker, capsys
) -> None:
    code = main(["evaluate", "--dataset", str(tiny_dataset), "--policy", str(evil_real)])
    assert_refused_in_one_line(capsys, code, marker, evil_real)


def test_fit_refuses_to_resume_from_a_crafted_checkpoint(
    tiny_dataset, mlflow_root, tiny_args, evil_real, marker, capsys
) -> None:
    args = [*tiny_args(tiny_dataset, mlflow_root), "--ckpt_path", str(evil_real)]
    code = main(["fit", *args])
    assert_refused_in_one_line(capsys, code, marker, evil_real)
    assert not (mlflow_root / "checkpoints").exists()  # refused before any run was created


def test_lightnings_resume_loads_weights_only_too(
    tiny_dataset, mlflow_root, tiny_args, target_only, evil_real, marker, monkeypatch
) -> None:
    # Lightning also loads files activeview never checked (SLURM's hpc_ckpt_*.ckpt): with our
    # check skipped, its own load must still refuse the payload.
    monkeypatch.setattr(fit_module, "resume_meta", lambda *args: {})
    args = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--ckpt_path", str(evil_real)]
    with pytest.raises(pickle.UnpicklingError, match="Weights only load failed"):
        fit_module.fit([*args, "--evaluation", "null"])
    assert not marker.exists()
