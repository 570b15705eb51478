"""A build that cannot work stops at once, in one line, and leaves nothing half-written."""

import dataclasses
import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from activeview.cli.main import main
from activeview.data import DatasetError, storage
from activeview.data.storage import plan_path, read_plan, write_plan
from activeview.world.config import load_world_config
from activeview.world.renderer import RendererError

SRC = str(Path(__file__).resolve().parents[2] / "src")
NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json"}


def run_cli(args: list[str], env: dict, timeout: float) -> subprocess.CompletedProcess:
    environment = {**os.environ, **env, "PYTHONPATH": SRC}
    command = [sys.executable, "-m", "activeview.cli.main", *args]
    return subprocess.run(command, env=environment, capture_output=True, text=True, timeout=timeout)


def test_a_build_without_egl_stops_in_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "dataset"
    args = ["dataset", "build", "--world", "configs/world/tiny.yaml", "--out", str(out)]
    result = run_cli([*args, "--no-progress"], NO_EGL, timeout=120)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: cannot create")
    assert "make system-deps" in result.stderr
    assert not out.exists()


def test_an_absurd_resolution_stops_the_build_in_one_line(tmp_path, capsys):
    config = tmp_path / "huge.yaml"
    text = Path("configs/world/tiny.yaml").read_text()
    config.write_text(text + "camera:\n  resolution: 100000\n")
    out = tmp_path / "dataset"
    assert main(["dataset", "build", "--world", str(config), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "camera.resolution 100000 is too large" in err and "at most 1024" in err
    assert not out.exists()


def test_the_renderer_refuses_a_size_its_textures_cannot_hold():
    camera = load_world_config("configs/world/tiny.yaml").camera
    from activeview.world.renderer import Renderer

    with pytest.raises(RendererError, match="set camera.resolution to at most"):
        Renderer(dataclasses.replace(camera, resolution=2048))


def test_a_full_disk_leaves_no_partial_plan(tiny_dataset, tmp_path, monkeypatch):
    record = read_plan(plan_path(tiny_dataset, "bathroom/test-000"), images=False)
    n = len(record.pose_heading)
    record = dataclasses.replace(
        record, rgb=np.zeros((n, 16, 16, 3), np.uint8), depth=np.zeros((n, 16, 16), np.float16)
    )
    real_write = storage._write_h5

    def write_then_fill(path, record, attrs):
        real_write(path, record, attrs)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(storage, "_write_h5", write_then_fill)
    path = tmp_path / "plans" / "bathroom" / "test-000.h5"
    with pytest.raises(DatasetError) as error:
        write_plan(path, record, {"schema_version": 1})
    message = str(error.value)
    assert "\n" not in message and str(path) in message and "no space left" in message
    assert list(path.parent.iterdir()) == []


def test_a_full_disk_while_writing_the_manifest_keeps_the_old_one(
    tiny_dataset, tmp_path, monkeypatch, capsys
):
    dataset = shutil.copytree(tiny_dataset, tmp_path / "dataset")
    before = (dataset / "manifest.json").read_bytes()

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_text", full)
    args = ["dataset", "build", "--world", "configs/world/tiny.yaml", "--out", str(dataset)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "manifest.json: no space left" in err
    assert (dataset / "manifest.json").read_bytes() == before
    assert not list(dataset.glob("*.partial"))
