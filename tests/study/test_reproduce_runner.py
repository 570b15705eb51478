"""The reproduction's run identity: the config hash that matches finished runs, run names."""

from __future__ import annotations

from activeview.study.presets import PlannedRun
from activeview.study.reproduce import run_config_hash, run_name


def test_the_config_hash_ignores_the_dataset_path_but_not_the_config(tmp_path):
    config = tmp_path / "dqn.yaml"
    config.write_text("seed_everything: 0\n")
    run = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/a", "--x", "1"))
    moved = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/b", "--x", "1"))
    changed = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/a", "--x", "2"))
    assert run_config_hash(run) == run_config_hash(moved) != run_config_hash(changed)
    before = run_config_hash(run)
    config.write_text("seed_everything: 1\n")
    assert run_config_hash(run) != before


def test_run_names_say_what_the_run_is_and_differ_by_observation():
    full = PlannedRun("dqn", "kitchen", 1, "rgb+depth+target+class")
    ablated = PlannedRun("dqn", "kitchen", 1, "depth+target+class")
    assert run_name(full) == "dqn/kitchen/seed1"
    assert run_name(ablated) == "dqn/kitchen/seed1/depth+target+class"
