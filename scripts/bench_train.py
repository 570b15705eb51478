"""Training throughput of an experiment config, and where the time goes; or the d3rlpy anchor.

    python scripts/bench_train.py --config configs/experiment/quickstart.yaml [--steps 30]
    python scripts/bench_train.py --anchor d3rlpy [--repeats 10] [--variant LABEL=JSON ...]

``--config`` builds the experiment's model and data module exactly as ``activeview fit`` does
(no trainer, no MLflow run), then times training steps split into data loading (sampling
windows, transitions or episodes and gathering their views) and forward/backward/optimiser
(with the target networks' updates) under the config's ``trainer.precision``, for any trained
method, and one online rollout of the configured number of episodes. Prints samples per second
(and supervised actions for windows) and the shares: data loading of a step,
rollouts of the online stage (one rollout per ``steps_per_epoch`` steps). It also prints the
step's compute rate (FLOP per step over its forward/backward/step time) beside the rate of a
large float32 matmul on the same device: how close the step comes to what the hardware does.

``--against "<overrides>"`` times instead the config's update against the same config with
those overrides appended (a lever's cost, e.g. ``--against "--model.init_args.fused_optimizer
true"``): two models built alike, each on its own fixed batches, ``--repeats`` interleaved
rounds of ``--steps`` updates each; the last line is ``against ratio: <with / without>x`` of the
median milliseconds per update.

``--device cuda`` runs either on the GPU (default ``cpu``): the device is named, batches are
copied to it inside the data-loading time, and every timed step ends with a synchronisation,
so the data-loading share says how long the GPU waits for data.

``--anchor d3rlpy`` times one update of d3rlpy 2.8.1's DiscreteDecisionTransformer and one
training step of activeview's DecisionTransformer (its defaults) at the same shape: batch 64,
context 10, embedding 128, 3 layers, 4 heads; d3rlpy reads a 4x64x64 uint8 view through its
Nature CNN (``PixelEncoderFactory(feature_size=128)``), activeview RGB 3x64x64 plus depth
1x64x64. Both train on one fixed batch (no data loading), in one process, in interleaved
repeats. Each ``--variant`` adds an activeview contestant with its own settings: a name of
``NAMED_VARIANTS`` or LABEL=JSON, a JSON object of ``precision`` (Lightning's
trainer.precision), ``observation`` (ObservationConfig fields; ``rgb``/``depth`` dicts of
ImageEncoderConfig fields; ``channels_last: false`` stacks the views NCHW), ``compile``,
``threads`` (``--threads`` sets every contestant's), ``dropout`` (the transformer's, 0.1 as
d3rlpy's) and ``prune_last_block`` (the DT's last block at the observation tokens alone).
The last line is ``anchor ratio: <activeview / d3rlpy>x`` of the median windows/s of the
defaults. Each
contestant's floating-point operations per update are counted as ``--config`` counts them; a
variant's line gives beside its ratio the one its work would allow at d3rlpy's own GFLOP/s
(fewer operations, or the same ones done faster?). The ``no-images`` variant, without image
encoders, bounds what any end-to-end encoder can reach. d3rlpy
lives outside the project's environment (it pins another gymnasium): ``make bench`` installs
it into build/d3rlpy, which ``--d3rlpy-path`` puts on sys.path here only.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import AbstractContextManager
from dataclasses import dataclass, fields, replace
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.plugins.precision import MixedPrecision, Precision
from torch.profiler import ProfilerActivity, profile
from torch.utils.flop_counter import FlopCounterMode

from activeview.algorithms.dt import DecisionTransformerModule
from activeview.cli.arguments import nest_null_overrides
from activeview.cli.fit import ActiveViewCLI
from activeview.envs import BatchedEnv
from activeview.evaluation.rollout import rollout
from activeview.models.decision_transformer import DTConfig
from activeview.models.encoders import ImageEncoderConfig, ObservationConfig
from activeview.policies.base import Policy
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.precision import native_cpu_bf16, resolve_precision
from activeview.world.catalog import N_ACTIONS, OBJECT_CLASSES

ANCHOR_BATCH, ANCHOR_CONTEXT, ANCHOR_SIZE = 64, 10, 64
ANCHOR_PRECISION = "32-true"  # the experiments' default trainer.precision (float32)


class ModelAndDataCLI(ActiveViewCLI):
    """The experiment's model and data module only."""

    def instantiate_trainer(self, **kwargs):
        return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config")
    parser.add_argument("--anchor", choices=["d3rlpy"])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--warmup-rounds", type=int, default=1, help="against: untimed rounds")
    parser.add_argument(
        "--repeats", type=int, default=10, help="anchor: timed steps each; against: rounds"
    )
    parser.add_argument("--variant", action="append", default=[], metavar="LABEL=JSON")
    parser.add_argument("--d3rlpy-path", default="build/d3rlpy")
    parser.add_argument("--threads", type=int, help="anchor: intra-op threads of all contestants")
    parser.add_argument("--device", default="cpu", help="cpu (default) or cuda[:index]")
    parser.add_argument("--against", metavar="OVERRIDES", help="config: time against these")
    parser.add_argument(
        "--ops", type=int, default=0, metavar="N", help="config: the N costliest operators"
    )
    args, overrides = parser.parse_known_args()
    args.device = bench_device(args.device)
    if (args.config is None) == (args.anchor is None):
        parser.error("give one of --config or --anchor")
    if args.anchor:
        if overrides:
            parser.error(f"unknown arguments: {' '.join(overrides)}")
        return bench_anchor(args)
    if args.against:
        return bench_against(args, overrides)
    return bench_config(args, overrides)


def precision_context(precision: str, device: torch.device) -> AbstractContextManager:
    """The autocast context Lightning's trainer wraps a training step in."""
    if precision in ("bf16-mixed", "16-mixed"):
        return MixedPrecision(precision, device=device.type).forward_context()
    return Precision().forward_context()


def bench_device(name: str) -> torch.device:
    """The device to time on, refused in one line when this machine has no such device."""
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit(f"--device {name}: no CUDA device is visible here; use --device cpu")
    return device


def emulates_bf16(device: torch.device) -> bool:
    """Whether bf16 runs emulated on ``device``: a CPU without bf16 units."""
    return device.type == "cpu" and not native_cpu_bf16()


def describe(device: torch.device) -> str:
    if device.type == "cuda":
        return f"{device} ({torch.cuda.get_device_name(device)})"
    units = "with" if native_cpu_bf16() else "without (bf16 emulated)"
    return f"cpu ({torch.get_num_threads()} threads, {units} bf16 units)"


def synchronize(device: torch.device) -> None:
    """Wait for the device's queued work, so a step's time is its compute, not its launch."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def to_device(batch: dict, device: torch.device) -> dict:
    return {
        key: value.to(device, non_blocking=True) if isinstance(value, torch.Tensor) else value
        for key, value in batch.items()
    }


def build_experiment(
    config: str, overrides: list[str], device: torch.device
) -> tuple[ModelAndDataCLI, str]:
    """The experiment's CLI (model and data module) and the precision ``activeview fit`` would
    train it in: bf16 falls back to float32 on a CPU without bf16 units."""
    cli = ModelAndDataCLI(
        L.LightningModule,
        TrajectoryDataModule,
        subclass_mode_model=True,
        run=False,
        args=["--config", config, *nest_null_overrides(overrides)],  # as `activeview fit`
        save_config_callback=None,
    )
    precision = cli.config_init.trainer.precision
    return cli, resolve_precision(precision, device.type == "cpu", native_cpu_bf16())


def bench_config(args: argparse.Namespace, overrides: list[str]) -> int:
    cli, precision = build_experiment(args.config, overrides, args.device)
    model, data, device = cli.model, cli.datamodule, args.device
    started = time.perf_counter()
    data.setup("fit")
    print(f"setup (bank + offline buffer): {time.perf_counter() - started:.1f} s")
    model.to(device)
    model.log_dict = lambda *args, **kwargs: None  # no trainer to log to
    train = update_step(model, precision, device)
    model.train()
    batches = endless(data.train_dataloader())
    load, compute = [], []
    for step in range(args.warmup + args.steps):
        t0 = time.perf_counter()
        batch = to_device(next(batches), device)
        synchronize(device)
        t1 = time.perf_counter()
        train(batch, step)
        synchronize(device)
        t2 = time.perf_counter()
        if step >= args.warmup:
            load.append(t1 - t0)
            compute.append(t2 - t1)
    step_time = float(np.mean(load) + np.mean(compute))
    samples = data.batch_size / step_time
    shape = f"{data.batch_size} {data.batch_kind}"
    if data.batch_kind == "windows":
        shape += f" x K={data.context}"
    print(f"device: {describe(device)}, batch {shape}, precision {precision}")
    print(
        f"training step: {step_time * 1e3:.0f} ms = data {np.mean(load) * 1e3:.1f} ms "
        f"({np.mean(load) / step_time:.1%}) + forward/backward/step {np.mean(compute) * 1e3:.0f} ms"
    )
    throughput = f"throughput: {samples:.1f} {data.batch_kind}/s"
    if "mask" in batch:
        throughput += f", {int(batch['mask'].sum()) / step_time:.0f} supervised actions/s"
    print(throughput)
    flops = step_flops(lambda: train(batch, 0))
    rate, reference = flops / np.mean(compute), matmul_rate(device)
    print(
        f"compute: {flops / 1e9:.2f} GFLOP per step, {rate / 1e9:.0f} GFLOP/s = "
        f"{rate / reference:.0%} of a {MATMUL_SIZE}^3 float32 matmul here "
        f"({reference / 1e9:.0f} GFLOP/s)"
    )
    if args.ops:
        print(f"operators by CPU self time over {args.steps} updates (torch.profiler):")
        for name, milliseconds, share in operator_shares(
            lambda: train(batch, 0), args.steps, args.ops
        ):
            print(f"  {name}: {milliseconds:.2f} ms per update ({share:.1%})")

    online = cli.config_init.online
    episodes = online.episodes_per_rollout if online is not None else 10
    env = BatchedEnv(
        data.bank,
        horizon=model.horizon,
        max_depth=model.max_depth,
        images=model.images,
    )
    model.eval()
    rollout_time = timed_rollout(
        model.policy(temperature=1.0), env, data.train_episode_ids[:episodes]
    )
    epoch = data.steps_per_epoch * step_time
    print(
        f"rollout of {episodes} episodes: {rollout_time * 1e3:.0f} ms; online epoch of "
        f"{data.steps_per_epoch} steps {epoch:.1f} s -> rollouts "
        f"{rollout_time / (epoch + rollout_time):.1%} of the online stage"
    )
    # Validation and evaluation play batches of this size with the greedy policy.
    batch = data.val_batch_size
    evaluation = timed_rollout(model.policy(), env, data.train_episode_ids[:batch])
    print(f"evaluation batch of {batch} episodes (greedy): {evaluation * 1e3:.0f} ms")
    return 0


def bench_against(args: argparse.Namespace, overrides: list[str]) -> int:
    extra = shlex.split(args.against)
    contestants = []
    for label, arguments in (("without", overrides), ("with", [*overrides, *extra])):
        cli, precision = build_experiment(args.config, arguments, args.device)
        model, data = cli.model, cli.datamodule
        data.setup("fit")
        model.to(args.device).train()
        model.log_dict = lambda *args, **kwargs: None  # no trainer to log to
        batches = endless(data.train_dataloader())
        fixed = [to_device(next(batches), args.device) for _ in range(args.steps)]
        contestants.append((label, update_step(model, precision, args.device), fixed))
    milliseconds: dict[str, list[float]] = {label: [] for label, _, _ in contestants}
    for round_ in range(args.warmup_rounds + args.repeats):
        for label, update, fixed in contestants:
            synchronize(args.device)
            started = time.perf_counter()
            for step, batch in enumerate(fixed):
                update(batch, step)
            synchronize(args.device)
            if round_ >= args.warmup_rounds:
                milliseconds[label].append((time.perf_counter() - started) / len(fixed) * 1e3)
    print(f"device: {describe(args.device)}, precision {precision}, {args.steps} updates a round")
    for label, times in milliseconds.items():
        print(f"{label} {args.against}: {rates_ms(times)} ms per update")
    ratio = np.median(milliseconds["with"]) / np.median(milliseconds["without"])
    print(f"against ratio: {ratio:.3f}x")
    return 0


def rates_ms(milliseconds: list[float]) -> str:
    low, median, high = np.percentile(milliseconds, [0, 50, 100])
    return f"min {low:.1f} / median {median:.1f} / max {high:.1f}"


def timed_rollout(policy: Policy, env: BatchedEnv, ids: np.ndarray) -> float:
    """Seconds of one rollout of ``policy`` over the episodes ``ids``."""
    started = time.perf_counter()
    with torch.no_grad():
        rollout(policy, env, ids, 0)
    return time.perf_counter() - started


def update_step(
    model: L.LightningModule, precision: str, device: torch.device
) -> Callable[[dict, int], None]:
    """One training update as the trainer runs it, target-network updates included: one
    optimiser over the returned loss, or the module's own optimisers (SAC's manual steps)."""
    optimizers = model.configure_optimizers()
    if isinstance(optimizers, dict):
        optimizers = optimizers["optimizer"]
    if not model.automatic_optimization:
        model.optimizers = lambda use_pl_optimizer=True: optimizers
        model.manual_backward = lambda loss, *args, **kwargs: loss.backward()

    def update(batch: dict, step: int) -> None:
        with precision_context(precision, device):
            loss = model.training_step(batch, step)
        if model.automatic_optimization:
            optimizers.zero_grad(set_to_none=True)
            loss.backward()
            optimizers.step()
        model.on_train_batch_end(None, batch, step)

    return update


def step_flops(step: Callable[[], None]) -> int:
    """Floating-point operations of one call of ``step``, forward and backward, as torch's
    FlopCounterMode counts them (matrix products, convolutions, attention; not elementwise)."""
    with FlopCounterMode(display=False) as counter:
        step()
    return counter.get_total_flops()


def operator_shares(
    step: Callable[[], None], repeats: int, top: int
) -> list[tuple[str, float, float]]:
    """The ``top`` operators by self CPU time over ``repeats`` calls of ``step``: (name,
    milliseconds per call, share of all operators' self time)."""
    with profile(activities=[ProfilerActivity.CPU]) as profiler:
        for _ in range(repeats):
            step()
    events = profiler.key_averages()
    total = sum(event.self_cpu_time_total for event in events)
    ranked = sorted(events, key=lambda event: event.self_cpu_time_total, reverse=True)[:top]
    return [
        (event.key, event.self_cpu_time_total / repeats / 1e3, event.self_cpu_time_total / total)
        for event in ranked
    ]


MATMUL_SIZE = 1024


def matmul_rate(device: torch.device, repeats: int = 10) -> float:
    """FLOP/s of the fastest of ``repeats`` float32 products of two MATMUL_SIZE^2 matrices: the
    rate this device's dense compute reaches, against which a step's own rate is read."""
    a, b = (torch.randn(MATMUL_SIZE, MATMUL_SIZE, device=device) for _ in range(2))
    best = float("inf")
    for _ in range(repeats + 1):
        started = time.perf_counter()
        torch.mm(a, b)
        synchronize(device)
        best = min(best, time.perf_counter() - started)
    return 2 * MATMUL_SIZE**3 / best


def endless(loader: Iterable) -> Iterator:
    """Batches past the end of an epoch (the loader yields ``steps_per_epoch`` per pass)."""
    while True:
        yield from loader


@dataclass(frozen=True)
class Variant:
    """One activeview contestant of the anchor (see the module docstring)."""

    precision: str = ANCHOR_PRECISION
    observation: ObservationConfig = ObservationConfig()
    compile: bool = False
    threads: int | None = None
    dropout: float = DTConfig.dropout
    prune_last_block: bool = DTConfig.prune_last_block


FAST_ENCODER = {"stem_stride": 4, "channels": [16, 32, 64]}
FAST_OBSERVATION = {"fuse_rgbd": True, "rgb": FAST_ENCODER, "depth": FAST_ENCODER}
# Variants by name (``--variant fast-encoders``): the encoder speed options of the README.
NAMED_VARIANTS = {
    "fast-encoders": {"observation": FAST_OBSERVATION},
    # The views stacked NCHW, as before observation.channels_last.
    "defaults-nchw": {"observation": {"channels_last": False}},
    "fast-encoders-nchw": {"observation": {**FAST_OBSERVATION, "channels_last": False}},
    "fast-encoders-pruned": {"observation": FAST_OBSERVATION, "prune_last_block": True},
    "fast-encoders-bf16": {"precision": "bf16-mixed", "observation": FAST_OBSERVATION},
    # No image encoder at all: the transformer, the target's box and the optimiser, which every
    # end-to-end encoder adds to, so its ratio bounds theirs.
    "no-images": {"observation": {"rgb": None, "depth": None}},
}


def parse_variant(text: str) -> tuple[str, Variant]:
    label, _, spec = text.partition("=")
    settings = json.loads(spec) if spec else dict(NAMED_VARIANTS.get(label, {}))
    if not spec and label not in NAMED_VARIANTS:
        names = ", ".join(NAMED_VARIANTS)
        raise SystemExit(f"--variant {label}: use LABEL=JSON or one of {names}")
    unknown = set(settings) - {field.name for field in fields(Variant)}
    if unknown:
        raise SystemExit(f"--variant {label}: unknown settings {sorted(unknown)}")
    observation = dict(settings.pop("observation", {}))
    for key in ("rgb", "depth"):
        if isinstance(observation.get(key), dict):
            observation[key] = ImageEncoderConfig(**observation[key])
    return label, replace(Variant(**settings), observation=ObservationConfig(**observation))


@dataclass
class Contestant:
    """A named training step and the parameter count of what it trains."""

    name: str
    step: Callable[[], None]
    parameters: int
    threads: int | None = None


def d3rlpy_contestant(path: str, rng: np.random.Generator, device: torch.device) -> Contestant:
    """d3rlpy's DiscreteDecisionTransformer at the anchor shape, one ``update`` per step."""
    if not Path(path, "d3rlpy").is_dir():
        raise SystemExit(f"d3rlpy is not installed under {path}: run `make bench` once")
    sys.path.insert(0, str(Path(path).resolve()))
    import d3rlpy
    from d3rlpy.dataset import TrajectoryMiniBatch

    config = d3rlpy.algos.DiscreteDecisionTransformerConfig(
        batch_size=ANCHOR_BATCH,
        context_size=ANCHOR_CONTEXT,
        max_timestep=ANCHOR_CONTEXT,
        num_heads=4,
        num_layers=3,
        encoder_factory=d3rlpy.models.PixelEncoderFactory(feature_size=128),
        observation_scaler=d3rlpy.preprocessing.PixelObservationScaler(),
    )
    algo = config.create(device=f"{device.type}:{device.index or 0}")
    algo.create_impl((4, ANCHOR_SIZE, ANCHOR_SIZE), N_ACTIONS)
    shape = (ANCHOR_BATCH, ANCHOR_CONTEXT)
    views = rng.integers(0, 256, (*shape, 4, ANCHOR_SIZE, ANCHOR_SIZE), dtype=np.uint8)
    zeros = np.zeros((*shape, 1), dtype=np.float32)
    batch = TrajectoryMiniBatch(
        observations=views.astype(np.float32),  # d3rlpy's batches are float32
        actions=rng.integers(0, N_ACTIONS, (*shape, 1)).astype(np.float32),
        rewards=zeros,
        returns_to_go=rng.random((*shape, 1), dtype=np.float32),
        terminals=zeros,
        timesteps=np.tile(np.arange(ANCHOR_CONTEXT, dtype=np.float32), (ANCHOR_BATCH, 1)),
        masks=np.ones(shape, dtype=np.float32),
        length=ANCHOR_CONTEXT,
    )
    parameters = sum(p.numel() for p in algo.impl.modules.transformer.parameters())
    return Contestant("d3rlpy DiscreteDecisionTransformer", lambda: algo.update(batch), parameters)


def anchor_batch(rng: np.random.Generator) -> dict[str, torch.Tensor]:
    """A batch of full windows in the data module's format (uint8 rgb, float16 depth)."""
    shape = (ANCHOR_BATCH, ANCHOR_CONTEXT)
    size = (ANCHOR_SIZE, ANCHOR_SIZE)
    arrays = {
        "rgb": rng.integers(0, 256, (*shape, 3, *size), dtype=np.uint8),
        "depth": (10 * rng.random((*shape, 1, *size))).astype(np.float16),
        "target": rng.random((*shape, 9), dtype=np.float32),
        "target_class": rng.integers(0, len(OBJECT_CLASSES), shape),
        "rtg": rng.random(shape, dtype=np.float32) * ANCHOR_CONTEXT,
        "timestep": np.tile(np.arange(ANCHOR_CONTEXT), (ANCHOR_BATCH, 1)),
        "action": rng.integers(0, N_ACTIONS, shape),
        "mask": np.ones(shape, dtype=bool),
    }
    return {key: torch.from_numpy(value) for key, value in arrays.items()}


def activeview_contestant(
    label: str, variant: Variant, seed: int, device: torch.device
) -> Contestant:
    """activeview's DT at the anchor shape: a training step as the trainer runs it."""
    torch.manual_seed(seed)
    dt = DTConfig(
        context=ANCHOR_CONTEXT,
        horizon=ANCHOR_CONTEXT,
        n_layer=3,
        n_head=4,
        n_embd=128,
        dropout=variant.dropout,
        prune_last_block=variant.prune_last_block,
    )
    module = DecisionTransformerModule(dt=dt, observation=variant.observation)
    module.log_dict = lambda *args, **kwargs: None  # no trainer to log to
    parameters = sum(p.numel() for p in module.parameters())
    module.to(device)
    batch = to_device(anchor_batch(np.random.default_rng(seed)), device)
    if variant.compile:
        module.model = torch.compile(module.model)
    optimizers = module.configure_optimizers()
    optimizer, schedule = optimizers["optimizer"], optimizers["lr_scheduler"]["scheduler"]
    module.train()

    def step() -> None:
        with precision_context(variant.precision, device):
            loss = module.training_step(batch, 0)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(module.parameters(), 1.0)
        optimizer.step()
        schedule.step()

    name = f"activeview DecisionTransformer [{label}]"
    return Contestant(name, step, parameters, variant.threads)


def rates(seconds: list[float]) -> str:
    windows = ANCHOR_BATCH / np.array(seconds)
    actions = windows * ANCHOR_CONTEXT
    low, mid, high = np.percentile(windows, [0, 50, 100])
    a_low, a_mid, a_high = np.percentile(actions, [0, 50, 100])
    return (
        f"windows/s min/median/max {low:.0f}/{mid:.0f}/{high:.0f}, "
        f"supervised actions/s {a_low:.0f}/{a_mid:.0f}/{a_high:.0f}, "
        f"median step {np.median(seconds) * 1e3:.0f} ms"
    )


def bench_anchor(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(0)
    variants = [("defaults", Variant())] + [parse_variant(text) for text in args.variant]
    device = args.device
    contestants = [d3rlpy_contestant(args.d3rlpy_path, rng, device)]
    contestants += [activeview_contestant(label, v, 0, device) for label, v in variants]
    default_threads = args.threads or torch.get_num_threads()
    times: list[list[float]] = [[] for _ in contestants]
    warmup = [0.0 for _ in contestants]  # compile time shows here
    # Warm-up steps are not timed (allocator, oneDNN kernels, compilation); then one step of
    # each contestant per round, so load swings on a shared machine hit all of them alike.
    for round_index in range(args.warmup + args.repeats):
        for index, contestant in enumerate(contestants):
            torch.set_num_threads(contestant.threads or default_threads)
            started = time.perf_counter()
            contestant.step()
            synchronize(device)
            if round_index >= args.warmup:
                times[index].append(time.perf_counter() - started)
            else:
                warmup[index] += time.perf_counter() - started
    flops = []
    for contestant in contestants:
        torch.set_num_threads(contestant.threads or default_threads)
        flops.append(step_flops(contestant.step))
    torch.set_num_threads(default_threads)
    print(
        f"anchor: batch {ANCHOR_BATCH} x context {ANCHOR_CONTEXT}, {ANCHOR_SIZE} px, "
        f"{args.repeats} interleaved repeats, {default_threads} threads, device "
        f"{describe(device)}"
    )
    for contestant, seconds, warm, work in zip(contestants, times, warmup, flops, strict=True):
        print(
            f"{contestant.name}: {contestant.parameters / 1e6:.2f} M parameters, "
            f"{args.warmup} warm-up steps {warm:.1f} s"
        )
        print(f"  {rates(seconds)}")
        print(f"  {work / 1e9:.2f} GFLOP per update, {work / np.median(seconds) / 1e9:.0f} GFLOP/s")
    reference = np.median(ANCHOR_BATCH / np.array(times[0]))
    ratios = [np.median(ANCHOR_BATCH / np.array(s)) / reference for s in times[1:]]
    # What each contestant would reach at d3rlpy's own compute rate: the ratio its work allows.
    work_ratios = [flops[0] / work for work in flops[1:]]
    for (label, variant), ratio, work_ratio in zip(variants, ratios, work_ratios, strict=True):
        line = f"variant {label}: {ratio:.2f}x d3rlpy"
        if label != variants[0][0]:
            line += f" ({ratio / ratios[0]:.2f}x the defaults)"
        line += f"; {work_ratio:.2f}x at d3rlpy's GFLOP/s"
        if variant.precision.startswith("bf16") and emulates_bf16(device):
            line += "; bf16 is emulated here, `activeview fit` would train it in 32-true"
        print(line)
    print(f"anchor ratio: {ratios[0]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
