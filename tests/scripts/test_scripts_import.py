"""Every benchmark script imports: a moved module breaks a script before anyone runs it."""

import importlib.util
import re
import sys
from dataclasses import replace
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).parents[2] / "scripts").glob("*.py"))


def load(script: Path, monkeypatch):
    spec = importlib.util.spec_from_file_location(f"script_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)  # top level only: each script runs under __main__
    return module


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda path: path.name)
def test_the_script_imports(script: Path, monkeypatch) -> None:
    assert callable(load(script, monkeypatch).main)


def test_the_training_benchmark_names_its_device_and_refuses_an_absent_gpu(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    cpu = bench.bench_device("cpu")
    assert bench.describe(cpu).startswith("cpu (") and bench.to_device({"n": 1}, cpu) == {"n": 1}
    monkeypatch.setattr(bench.torch.cuda, "is_available", lambda: False)
    with pytest.raises(SystemExit, match="--device cuda: no CUDA device is visible here"):
        bench.bench_device("cuda")


@pytest.mark.parametrize("units", [True, False])
def test_the_anchor_flags_bf16_variants_emulated_on_a_cpu_without_bf16_units(
    monkeypatch, units: bool
) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    monkeypatch.setattr(bench, "native_cpu_bf16", lambda: units)
    assert bench.emulates_bf16(bench.torch.device("cpu")) is not units
    assert not bench.emulates_bf16(bench.torch.device("cuda"))


def test_the_training_benchmark_counts_a_steps_flops_forward_and_backward(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    torch = bench.torch
    layer, x = torch.nn.Linear(8, 16, bias=False), torch.ones(4, 8)

    def step() -> None:
        layer(x).sum().backward()

    # 2 * 4 * 8 * 16 for the product, as much again for the weight's gradient (x needs none).
    assert bench.step_flops(step) == 2 * (2 * 4 * 8 * 16)
    assert bench.matmul_rate(bench.bench_device("cpu"), repeats=1) > 0


def test_the_training_benchmark_ranks_operators_by_self_time(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    torch = bench.torch
    a, b = torch.ones(512, 512), torch.ones(1024, 1024)

    def step() -> None:  # about 3 ms of product against 0.3 ms of elementwise work
        torch.mm(a, a)
        b.add_(1.0)

    ranked = bench.operator_shares(step, repeats=3, top=2)
    assert [name for name, _, _ in ranked] == ["aten::mm", "aten::add_"]
    assert all(milliseconds > 0 for _, milliseconds, _ in ranked)
    assert ranked[0][2] > ranked[1][2] and sum(share for _, _, share in ranked) <= 1.0


def test_the_training_benchmark_runs_sacs_own_optimisers_and_target_updates(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    torch = bench.torch
    from activeview.algorithms.sac import SACModule
    from activeview.models import ObservationConfig, TargetEncoderConfig
    from activeview.models.q_network import QNetworkConfig
    from activeview.training.windows import NEXT

    target = TargetEncoderConfig(hidden=16, features=16)
    observation = ObservationConfig(rgb=None, depth=None, target=target)
    module = SACModule(QNetworkConfig(embed_dim=16, hidden=(16,)), observation, tau=0.5)
    n = 8
    views = {"target": torch.rand(n, 9), "target_class": torch.zeros(n, dtype=torch.int64)}
    views["timestep"] = torch.zeros(n, dtype=torch.int64)
    batch = views | {NEXT + key: value for key, value in views.items()}
    batch |= {"action": torch.zeros(n, dtype=torch.int64), "reward": torch.ones(n)}
    batch["done"] = torch.zeros(n, dtype=torch.bool)
    networks = (module.model, module.q1, module.q2, module.q1_target, module.q2_target)
    before = [torch.nn.utils.parameters_to_vector(net.parameters()).clone() for net in networks]
    alpha = module.log_alpha.item()
    module.log_dict = lambda *args, **kwargs: None
    bench.update_step(module, "32-true", bench.bench_device("cpu"))(batch, 0)
    after = [torch.nn.utils.parameters_to_vector(net.parameters()) for net in networks]
    assert all(not torch.equal(b, a) for b, a in zip(before, after, strict=True))
    assert module.log_alpha.item() != alpha and int(module.updates) == 1


def test_every_named_anchor_variant_parses_and_no_images_has_no_image_encoder(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    variants = dict(bench.parse_variant(name) for name in bench.NAMED_VARIANTS)
    assert variants["fast-encoders"].observation.fuse_rgbd
    pruned = variants["fast-encoders-pruned"]
    assert pruned.prune_last_block and not variants["fast-encoders"].prune_last_block
    assert pruned.observation == variants["fast-encoders"].observation
    nchw = variants["fast-encoders-nchw"].observation
    assert replace(nchw, channels_last=True) == variants["fast-encoders"].observation
    assert not variants["defaults-nchw"].observation.channels_last
    bare = variants["no-images"].observation
    assert bare.rgb is None and bare.depth is None and bare.target is not None
    with pytest.raises(SystemExit, match="--variant absent: use LABEL=JSON"):
        bench.parse_variant("absent")


def test_the_sampler_coverage_prints_each_fit_and_opens_no_tracking_run(
    monkeypatch, tmp_path, tiny_dataset, capsys
) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "sampler_coverage"]
    coverage = load(script, monkeypatch)
    experiment = Path("configs/experiment/tiny.yaml").resolve()
    ablation = tmp_path / "ablation.yaml"
    ablation.write_text(
        f"dataset: {tiny_dataset}\nexperiment: coverage\nseeds: [0, 1]\nlevers:\n"
        f"  uniform: {{config: {experiment}, overrides: {{data.sampler: uniform}}}}\n"
    )
    monkeypatch.chdir(tmp_path)  # the experiment's tracking root, mlruns/, would land here
    monkeypatch.setattr(sys, "argv", ["sampler_coverage.py", "--ablation", str(ablation)])
    assert coverage.main() == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(" (")[0] for line in lines] == ["uniform seed 0", "uniform seed 1"]
    assert all("ess 64.0 of 64" in line for line in lines)  # uniform: every trajectory alike
    assert not (tmp_path / "mlruns").exists()


def test_the_training_benchmark_times_a_lever_against_its_config(
    monkeypatch, capsys, tiny_dataset, target_only
) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "bench_train"]
    bench = load(script, monkeypatch)
    lever = "--model.init_args.fused_optimizer true"
    arguments = ["--config", "configs/experiment/tiny.yaml", "--data.dataset", str(tiny_dataset)]
    arguments += [*target_only, "--against", lever, "--steps", "2", "--repeats", "2"]
    monkeypatch.setattr(sys, "argv", ["bench_train.py", *arguments])
    assert bench.main() == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-3].startswith(f"without {lever}: min ") and lines[-3].endswith(" ms per update")
    assert lines[-2].startswith(f"with {lever}: min ")
    assert re.fullmatch(r"against ratio: \d+\.\d{3}x", lines[-1])


def test_the_profile_shares_count_each_stack_once_and_drop_line_numbers(monkeypatch) -> None:
    (script,) = [path for path in SCRIPTS if path.stem == "profile_shares"]
    shares = load(script, monkeypatch)
    stacks = shares.read_stacks(
        [
            "main (a.py:1);step (b.py:5);step (b.py:9);mm (c.py:2) 6",
            "main (a.py:1);rollout (d.py:3) 3",
            "main (a.py:2) 1",
        ]
    )
    assert stacks[0] == (["main (a.py)", "step (b.py)", "step (b.py)", "mm (c.py)"], 6)
    assert shares.inclusive_share(stacks, "step (b.py)") == 0.6  # a recursive frame once
    assert shares.inclusive_share(stacks, "main (") == 1.0
    assert shares.self_shares(stacks)[:2] == [("mm (c.py)", 0.6), ("rollout (d.py)", 0.3)]
