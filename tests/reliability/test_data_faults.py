"""Fault injection on the dataset side: kill -9, dead workers, no EGL, full and read-only disks,
a corrupted plan. Each fault ends in exact resumption or in one line naming the fix."""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from activeview.cli.main import main
from activeview.data.inspect import verify_dataset
from activeview.data.storage import plan_path, read_manifest
from activeview.utils.hashing import file_sha256

SRC = str(Path(__file__).resolve().parents[2] / "src")
WORLD = "configs/world/tiny.yaml"
TIMEOUT = 600  # seconds; a hang fails the test instead of the suite


def start_build(out: Path, env: dict | None = None) -> subprocess.Popen:
    command = [sys.executable, "-m", "activeview.cli.main", "dataset", "build"]
    command += ["--world", WORLD, "--out", str(out), "--workers", "2", "--no-progress"]
    environment = {**os.environ, "PYTHONPATH": SRC, **(env or {})}
    return subprocess.Popen(
        command,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: kill -9 reaches the workers too
    )


def wait_for(condition, timeout: float = TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("the build made no progress")
        time.sleep(0.1)


def build_workers(pid: int) -> list[int]:
    """The pool's worker processes under ``pid`` (not multiprocessing's resource tracker)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    workers = []
    for child in map(int, children):
        with contextlib.suppress(FileNotFoundError):
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
            if b"spawn_main" in cmdline:
                workers.append(child)
    return workers


def plan_files(root: Path) -> list[Path]:
    return sorted((root / "plans").rglob("*.h5"))


@contextlib.contextmanager
def tmpfs(path: Path, options: str):
    """A small tmpfs at ``path`` (skips the test unless this process may mount one)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    path.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)])
    if mounted.returncode != 0:
        pytest.skip("mount -t tmpfs is not permitted here")
    try:
        yield path
    finally:
        subprocess.run(["umount", str(path)], check=True)


@pytest.mark.slow
def test_kill_9_during_build_then_resume_gives_byte_identical_plans(tiny_dataset, tmp_path):
    out = tmp_path / "dataset"
    build = start_build(out)
    wait_for(lambda: len(plan_files(out)) >= 1)
    os.killpg(build.pid, signal.SIGKILL)
    build.wait()
    assert len(plan_files(out)) < len(read_manifest(tiny_dataset)["plans"])
    resumed = start_build(out)
    _, err = resumed.communicate(timeout=TIMEOUT)
    assert resumed.returncode == 0, err
    clean = read_manifest(tiny_dataset)["plans"]
    assert {name: file_sha256(plan_path(out, name)) for name in clean} == {
        name: entry["sha256"] for name, entry in clean.items()
    }
    assert verify_dataset(out) == [] and not list(out.rglob("*.partial"))


@pytest.mark.slow
def test_a_killed_worker_stops_the_build_in_one_line(tmp_path):
    out = tmp_path / "dataset"
    build = start_build(out)
    wait_for(lambda: build_workers(build.pid))
    os.kill(build_workers(build.pid)[0], signal.SIGKILL)
    _, err = build.communicate(timeout=TIMEOUT)
    assert build.returncode == 2
    assert err.strip().splitlines()[-1].startswith("error: a dataset build worker died")
    assert not list(out.rglob("*.partial"))


WORKERS_WITHOUT_EGL = """
import os, sys
from activeview.data.build import _Job, _run_jobs
from activeview.world.config import load_world_config

if __name__ == "__main__":
    config = load_world_config("configs/world/tiny.yaml")
    os.environ["__EGL_VENDOR_LIBRARY_FILENAMES"] = "/nonexistent.json"  # the workers only
    jobs = [_Job(config, sys.argv[1], "bathroom", split, 0) for split in ("train", "test")]
    _run_jobs(jobs, workers=2, progress=False)
"""


@pytest.mark.slow
def test_workers_that_cannot_start_the_renderer_stop_the_build(tmp_path):
    script = tmp_path / "workers.py"
    script.write_text(WORKERS_WITHOUT_EGL)
    environment = {**os.environ, "PYTHONPATH": SRC}
    result = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "dataset")],
        env=environment,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 1
    assert "RendererError: cannot create a headless OpenGL (EGL) context" in result.stderr
    assert "make system-deps" in result.stderr
    assert not (tmp_path / "dataset").exists()


@pytest.mark.slow
def test_a_full_disk_stops_the_build_in_one_line_without_partial_files(tmp_path):
    with tmpfs(tmp_path / "small", "size=2m") as small:
        out = small / "dataset"
        build = start_build(out)
        _, err = build.communicate(timeout=TIMEOUT)
        assert build.returncode == 2
        assert err.count("\n") == 1 and "no space left on its device" in err
        assert not list(out.rglob("*.partial")) and not plan_files(out)


def test_a_read_only_place_is_one_line(tmp_path, capsys):
    with tmpfs(tmp_path / "ro", "ro,size=1m") as read_only:
        out = read_only / "dataset"
        assert main(["dataset", "build", "--world", WORLD, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{out}: it is on a read-only file system" in err


def test_a_corrupted_plan_is_refused_by_every_command(tiny_dataset, tmp_path, capsys):
    dataset = shutil.copytree(tiny_dataset, tmp_path / "dataset")
    path = plan_path(dataset, "kitchen/test-000")
    with h5py.File(path, "r+") as f:
        labels = f["object_label"][()]
        labels[0] ^= np.int16(1)  # the bit flip that once gave a precision of 1.381
        f["object_label"][...] = labels

    def run(*argv) -> tuple[int, str, str]:
        code = main([str(a) for a in argv])
        out = capsys.readouterr()
        return code, out.out, out.err

    code, _, err = run("evaluate", "--dataset", dataset, "--policy", "expert", "--episodes", 20)
    assert code == 2 and err.count("\n") == 1 and f"{path}: object_label[0]" in err
    code, out, _ = run("dataset", "verify", dataset)
    assert code == 1 and "kitchen/test-000: checksum" in out
    code, out, _ = run("dataset", "verify", "--deep", dataset)
    assert code == 1 and "disagrees with object_kind" in out
    code, _, err = run("dataset", "build", "--world", WORLD, "--out", dataset)
    assert code == 2 and f"{path} does not match the sha256" in err
