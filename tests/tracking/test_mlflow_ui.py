"""The MLflow UI, in a real browser, shows a study's runs by name and charts their metrics.

Starts ``mlflow server`` on a loopback port over a store written by activeview's logger and
reads the rendered pages with headless Chromium (Debian's ``chromium``; skipped without it).
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from activeview.tracking import TrackingConfig, make_logger, resolve_tracking_uri, run_tags

CHROMIUM = shutil.which("chromium")
HOST = "127.0.0.1"
SERVER_START_S = 120.0
PAGE_BUDGET_MS = 20_000  # virtual time the page's scripts get to fetch and draw
NAMES = ("dt-online-expert/kitchen/seed0", "dt-online-expert/kitchen/seed1")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install)"),
]


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind((HOST, 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, str, list[str]]:
    """A store with two runs of one study, each with a val/reward_mean curve."""
    root = tmp_path_factory.mktemp("ui") / "mlruns"
    config = TrackingConfig(root=str(root), experiment="ui-study")
    run_ids = []
    for seed in (0, 1):
        tags = run_tags("dt-online-expert", ["kitchen"], "rgb+depth+target+class", seed)
        logger = make_logger(config, tags)
        for step in range(6):
            logger.log_metrics({"val/reward_mean": 1.5 + 0.2 * step + 0.1 * seed}, step=step)
        logger.finalize("success")
        run_ids.append(logger.run_id)
    return root, logger.experiment_id, run_ids


@pytest.fixture(scope="module")
def server(study) -> Iterator[str]:
    root, _, _ = study
    uri, _ = resolve_tracking_uri(TrackingConfig(root=str(root)))
    port = _free_port()
    command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", uri]
    command += ["--default-artifact-root", str(root / "artifacts"), "--host", HOST]
    command += ["--port", str(port), "--workers", "1"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://{HOST}:{port}"
    try:
        deadline = time.monotonic() + SERVER_START_S
        while not _healthy(url):
            if process.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"mlflow server did not come up on {url}")
            time.sleep(1.0)
        yield url
    finally:
        process.terminate()
        process.wait(timeout=30)


def _healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(f"{url}/health", timeout=2) as response:
            return response.status == 200
    except OSError:
        return False


def chromium(page: str, profile: Path, *extra: str) -> str:
    """The DOM of ``page`` after its scripts ran (or what ``extra`` asks for, e.g. a screenshot)."""
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        f"--virtual-time-budget={PAGE_BUDGET_MS}",
        *(extra or ("--dump-dom",)),
        page,
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    return done.stdout


def test_the_runs_page_lists_the_study_s_runs_by_name(server, study, tmp_path) -> None:
    _, experiment_id, _ = study
    dom = chromium(f"{server}/#/experiments/{experiment_id}/runs", tmp_path / "profile")
    for name in NAMES:
        assert name in dom


def test_comparing_two_runs_charts_their_metric(server, study, tmp_path) -> None:
    _, experiment_id, run_ids = study
    page = f"{server}/#/compare-runs?runs={json.dumps(run_ids)}&experiments=[\"{experiment_id}\"]"
    dom = chromium(page, tmp_path / "profile")
    assert "Comparing 2 Runs" in dom
    assert all(name in dom for name in NAMES)
    assert "val/reward_mean" in dom and "js-plotly-plot" in dom  # the parallel-coordinates chart
    shot = tmp_path / "compare.png"
    size = ("--window-size=1280,900", "--hide-scrollbars")
    chromium(page, tmp_path / "shot", *size, f"--screenshot={shot}")
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
