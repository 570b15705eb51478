"""Reproduction presets (``configs/reproduce/*.yaml``) and the runs they plan.

A preset names the dataset, the methods of Table I, the room categories, the seeds, per-method
overrides of the experiment configs, the ablation of Table II, how the fits run (the launcher,
its workers, GPUs or SLURM job array), the MLflow experiment and tracking root, and the
evaluation protocol. It is validated whole before anything runs: an unknown key, method,
category or preset, or a missing dataset or experiment config, is a one-line
:class:`ConfigError` naming the thing and the fix.

Every run is identified by the tags ``activeview fit`` records (method, category, seed,
observation), so a reproduction recognises the runs it has already finished. Relative paths in
a preset are relative to the working directory, as in the experiment configs.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeview.data.storage import DatasetError, read_manifest
from activeview.models.encoders import ImageEncoderConfig, ObservationConfig, TargetEncoderConfig
from activeview.policies import REFERENCE_POLICIES
from activeview.study.paper import (
    LEARNED_METHODS,
    METHOD_NAMES,
)
from activeview.study.results import BootstrapConfig
from activeview.tracking import default_run_name
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.fit import EvaluationConfig
from activeview.utils.config import from_mapping, load_yaml
from activeview.utils.errors import ConfigError
from activeview.world.catalog import CATEGORIES

PRESET_DIR = Path("configs") / "reproduce"
EXPERIMENT_DIR = Path("configs") / "experiment"
_CHECKOUT = Path(__file__).resolve().parents[3]  # the source checkout holding configs/
ALL_METHODS = "all"  # the overrides key applied to every trained method
# Observation tags of the reference policies: they read the simulator's state, not views.
REFERENCE_OBSERVATION = {"random": "none", "expert": "state", "oracle": "state"}
OBSERVATION_KEY = "model.init_args.observation"
# Table II's variants: the image encoders each one turns off.
VARIANT_OFF: dict[str, tuple[str, ...]] = {
    "rgb+depth": (),
    "without-rgb": ("rgb",),
    "without-depth": ("depth",),
    "without-both": ("rgb", "depth"),
}
LAUNCHERS = ("local", "submitit")  # activeview.study.launchers
EXECUTORS = ("slurm", "local")  # submitit's: sbatch, or processes on this machine
# offline method -> the online method whose fit begins with it: the online config's first
# ``online.start_epoch`` epochs are the offline config's fit, update for update (a preset's
# ``offline_from_online``).
OFFLINE_STAGE_OF = {
    "dt-offline": "dt-online-expert",
    "cql-sac-offline": "cql-sac-online",
    "cql-dqn-offline": "cql-dqn-online",
}
# What an online config may set beyond its offline counterpart: settings of its online stage.
ONLINE_STAGE_KEYS = (
    "online",
    "model.init_args.online_entropy_weight",
    "model.init_args.online_cql_alpha",
    "model.init_args.epsilon_end",
    "model.init_args.exploration_epochs",
)
# Where the two configs differ by design: the method's name, the run length, the experiment.
OWN_KEYS = ("model.init_args.method", "trainer.max_epochs", "tracking")
# What decides the offline fit's length and the online fit's offline stage: not an override.
STAGE_LENGTH_KEYS = ("trainer.max_epochs", "online")
# Set by the preset for every run (its identity and evaluation), never by an override.
PROTOCOL_KEYS = (
    "data.dataset",
    "data.categories",
    "data.seed",
    "seed_everything",
    "evaluation",
    "tracking",
    "config",
)


@dataclass(frozen=True)
class SlurmConfig:
    """The job array of ``--launcher submitit`` (the preset's ``slurm`` key).

    Args:
        executor: ``slurm`` submits with sbatch; ``local`` runs the jobs as processes of this
            machine through submitit (to try a preset before a cluster, and in the tests).
        partition: the SLURM partition; null = the cluster's default.
        time_min: each job's time limit, minutes.
        cpus_per_task: CPU cores of each job, and its fit's torch threads.
        gpus_per_task: GPUs of each job (SLURM sets its ``CUDA_VISIBLE_DEVICES``).
        mem_gb: memory of each job; null = the partition's default.
        array_parallelism: jobs of the array running at once (sbatch ``--array=...%N``).
        log_folder: submitit's folder (job scripts, pickles, each job's stdout and stderr);
            null = ``<out>/submitit``. On SLURM it must be on a disk the nodes share.
        setup: shell lines each job runs first, e.g. ``source .venv/bin/activate``.
    """

    executor: str = "slurm"
    partition: str | None = None
    time_min: int = 240
    cpus_per_task: int = 4
    gpus_per_task: int = 0
    mem_gb: int | None = None
    array_parallelism: int = 64
    log_folder: str | None = None
    setup: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"unknown executor {self.executor!r}: use {', '.join(EXECUTORS)}")
        for key in ("time_min", "cpus_per_task", "array_parallelism"):
            if getattr(self, key) < 1:
                raise ValueError(f"{key} must be a positive integer, got {getattr(self, key)}")
        if self.gpus_per_task < 0:
            raise ValueError(f"gpus_per_task must be >= 0, got {self.gpus_per_task}")


@dataclass(frozen=True)
class Preset:
    name: str
    dataset: Path
    experiment: str
    tracking_root: Path
    workers: int
    methods: tuple[str, ...]
    categories: tuple[str, ...]
    seeds: tuple[int, ...]
    configs: Mapping[str, Path]  # trained method -> experiment YAML
    overrides: Mapping[str, tuple[str, ...]]  # trained method -> extra `activeview fit` args
    ablation_method: str | None = None
    ablation: tuple[str, ...] = ()  # Table II variants, names of VARIANT_OFF
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    bootstrap: BootstrapConfig = field(default_factory=BootstrapConfig)
    launcher: str = "local"  # a name of LAUNCHERS
    gpus: tuple[int, ...] | None = None  # local workers' devices; None = every visible one
    slurm: SlurmConfig = field(default_factory=SlurmConfig)
    offline_from_online: bool = False
    start_first: tuple[str, ...] = ()  # trained methods a sitting starts first, in this order


@dataclass(frozen=True)
class PlannedRun:
    """One run of the reproduction: a reference evaluation, an ``activeview fit``, or the
    offline stage of another run's fit (``source``, a preset's ``offline_from_online``)."""

    method: str
    category: str
    seed: int
    observation: str  # the observation tag the run records
    config: Path | None = None  # None: a reference policy or an offline stage, in process
    args: tuple[str, ...] = ()  # `activeview fit` arguments after the config
    source: PlannedRun | None = None  # the online fit whose offline stage this run reports

    @property
    def is_reference(self) -> bool:
        return self.config is None and self.source is None

    @property
    def key(self) -> tuple[str, str, int, str]:
        return (self.method, self.category, self.seed, self.observation)

    @property
    def label(self) -> str:
        return f"{self.method}-{self.category}-seed{self.seed}-{self.observation}"


def run_config_hash(run: PlannedRun, *extra: object) -> str:
    """A hash of what ``run`` computes apart from its data: method, key, experiment YAML and
    arguments (the dataset's path left out: the world hash stands for the data)."""
    pairs = list(zip(run.args[::2], run.args[1::2], strict=False))
    payload = {
        "key": list(run.key),
        "config": run.config.read_text() if run.config is not None else "",
        "args": [pair for pair in pairs if pair[0] != "--data.dataset"],
        "extra": [str(item) for item in extra],
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def run_name(run: PlannedRun) -> str:
    """The MLflow run name: unique within a study, since its parts are the run's key."""
    name = default_run_name(
        {"method": run.method, "category": run.category, "seed": str(run.seed)}
        | {"observation": run.observation}
    )
    assert name is not None
    return name


# --- Loading ------------------------------------------------------------------------------------


def resolve_preset(preset: str) -> Path:
    """The YAML of a preset name (``configs/reproduce/<name>.yaml``) or path."""
    if preset.endswith((".yaml", ".yml")) or "/" in preset:
        path = Path(preset)
        if not path.is_file():
            raise ConfigError(f"preset file {path} does not exist: check the path")
        return path
    path = _shipped(PRESET_DIR / f"{preset}.yaml")
    if path.is_file():
        return path
    names = sorted(p.stem for p in (_CHECKOUT / PRESET_DIR).glob("*.yaml"))
    raise ConfigError(
        f"unknown preset {preset!r}: use one of {', '.join(names)} (configs/reproduce/) "
        "or the path of a preset .yaml"
    )


@dataclass(frozen=True)
class AblationSpec:
    """Table II's ablation: ``method`` trained on each observation variant."""

    method: str = "dt-online-expert"
    variants: tuple[str, ...] = tuple(VARIANT_OFF)

    def __post_init__(self) -> None:
        if self.method not in LEARNED_METHODS:
            raise ValueError(
                f"unknown ablation method {self.method!r}: use {', '.join(LEARNED_METHODS)}"
            )
        _check_names(self.variants, "variants", tuple(VARIANT_OFF))


@dataclass(frozen=True)
class PresetFile:
    """A preset YAML as written, checked key by key by :func:`from_mapping`.

    Args:
        dataset: the interactive dataset every run uses.
        methods: Table I's methods (tags of :data:`METHOD_NAMES`).
        experiment: the MLflow experiment; null = ``reproduce-<preset name>``.
        tracking_root: the local MLflow store (and checkpoints) folder.
        workers: fits run in parallel by the local launcher.
        launcher: ``local`` (subprocesses on this machine) or ``submitit`` (a SLURM job array,
            settings in ``slurm``).
        gpus: the local workers' GPUs, worker ``i`` on ``gpus[i % len(gpus)]``; null = every
            GPU this process sees when there are several, else no pinning.
        slurm: the submitit launcher's job array (:class:`SlurmConfig`).
        categories: room categories; null = every category of the dataset.
        seeds: training seeds, one run each.
        configs: trained method -> experiment YAML (default ``configs/experiment/<method>.yaml``).
        overrides: trained method (or ``all``) -> ``{fit key: value}``.
        ablation: Table II's ablation, null = none.
        evaluation: how every run is evaluated.
        bootstrap: the tables' bootstrap intervals.
        offline_from_online: a shortcut of the study, not a change of method: an offline method
            whose online counterpart the preset also trains (DT-Offline and DT-Online-Expert,
            CQL-SAC-Offline and -Online, CQL-DQN-Offline and -Online) takes its rows from the
            offline stage of that method's fit of the same category and seed, instead of a fit
            of its own: the same updates, evaluated at the offline stage's best-validation
            checkpoint, as its own fit would be. The two configs and overrides must agree
            outside the online stage (checked). Default false: every method its own fit.
        start_first: trained methods whose fits a sitting starts before the others, in this
            order; the rest follow with the most gradient updates first. Updates do not weigh
            alike across methods (a DT update costs about twice a SAC one), so a preset lists
            its longest fits here, as measured, and the sitting does not end on one of them
            running alone. Default: none, every fit by its gradient updates.
    """

    dataset: str
    methods: tuple[str, ...]
    experiment: str | None = None
    tracking_root: str = "mlruns"
    workers: int = 1
    categories: tuple[str, ...] | None = None
    seeds: tuple[int, ...] = (0,)
    configs: dict[str, str] = field(default_factory=dict)
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    ablation: AblationSpec | None = None
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    bootstrap: BootstrapConfig = field(default_factory=BootstrapConfig)
    launcher: str = "local"
    gpus: tuple[int, ...] | None = None
    slurm: SlurmConfig = field(default_factory=SlurmConfig)
    offline_from_online: bool = False
    start_first: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_names(self.methods, "methods", tuple(METHOD_NAMES))
        trained = [m for m in self.methods if m in LEARNED_METHODS]
        for method in self.start_first:
            if method not in trained:
                raise ValueError(
                    f"start_first: {method!r} is not a trained method of this preset: "
                    f"use {', '.join(trained)}"
                )
        if len(set(self.start_first)) < len(self.start_first):
            raise ValueError("start_first lists a method twice")
        if self.launcher not in LAUNCHERS:
            raise ValueError(f"unknown launcher {self.launcher!r}: use {', '.join(LAUNCHERS)}")
        if self.gpus is not None and (not self.gpus or min(self.gpus) < 0):
            raise ValueError(f"gpus must be a non-empty list of device indices, got {self.gpus}")
        if self.categories is not None:
            _check_names(self.categories, "categories", CATEGORIES)
        if not self.seeds or min(self.seeds) < 0 or len(set(self.seeds)) < len(self.seeds):
            raise ValueError(f"seeds must be distinct integers >= 0, got {list(self.seeds)}")
        if self.workers < 1:
            raise ValueError(f"workers must be a positive integer, got {self.workers}")


def _check_names(names: Sequence[str], key: str, known: Sequence[str]) -> None:
    """A non-empty list of distinct names among ``known`` (``key`` is the plural list name)."""
    singular = "category" if key == "categories" else key.removesuffix("s")
    if not names:
        raise ValueError(f"{key} must be a non-empty list")
    for name in names:
        if name not in known:
            raise ValueError(f"unknown {singular} {name!r} in {key}: use {', '.join(known)}")
    if len(set(names)) < len(names):
        raise ValueError(f"{key} lists a name twice")


def load_preset(preset: str, changes: Mapping[str, Any] | None = None) -> Preset:
    """Read and validate a preset; ``changes`` replace top-level keys (command-line options),
    a mapping (``{"slurm": {"partition": "gpu"}}``) only the keys it gives."""
    path = resolve_preset(preset)
    raw = load_yaml(path)
    for key, value in (changes or {}).items():
        if isinstance(value, Mapping):
            given = {name: v for name, v in value.items() if v is not None}
            if given:
                raw[key] = {**(raw.get(key) or {}), **given}
        elif value is not None:
            # Command-line paths arrive as Path objects; the file holds strings.
            raw[key] = str(value) if isinstance(value, Path) else value
    try:
        spec = from_mapping(PresetFile, raw, "")
    except ConfigError as error:
        raise ConfigError(f"preset {path}: {error}") from None
    return _resolve(path, spec)


def _resolve(path: Path, spec: PresetFile) -> Preset:
    """The preset's runs' settings, checked against the dataset and the experiment configs."""
    where = f"preset {path}"
    dataset = Path(spec.dataset)
    ablation_method = None if spec.ablation is None else spec.ablation.method
    trained = [m for m in (*spec.methods, ablation_method) if m in LEARNED_METHODS]
    configs = _configs(spec.configs, trained, where)
    overrides = _overrides(spec.overrides, trained, where)
    if spec.offline_from_online:
        for offline, online in offline_stage_pairs(spec.methods):
            check_offline_stage(offline, online, configs, overrides, where)
    return Preset(
        name=path.stem,
        dataset=dataset,
        experiment=spec.experiment or f"reproduce-{path.stem}",
        tracking_root=Path(spec.tracking_root),
        workers=spec.workers,
        methods=spec.methods,
        categories=_categories(spec.categories, dataset, where),
        seeds=spec.seeds,
        configs=configs,
        overrides=overrides,
        ablation_method=ablation_method,
        ablation=() if spec.ablation is None else spec.ablation.variants,
        evaluation=spec.evaluation,
        bootstrap=spec.bootstrap,
        launcher=spec.launcher,
        gpus=spec.gpus,
        slurm=spec.slurm,
        offline_from_online=spec.offline_from_online,
        start_first=spec.start_first,
    )


def offline_stage_pairs(methods: Sequence[str]) -> list[tuple[str, str]]:
    """(offline, online) methods of :data:`OFFLINE_STAGE_OF` that ``methods`` both hold."""
    return [(off, on) for off, on in OFFLINE_STAGE_OF.items() if off in methods and on in methods]


def check_offline_stage(
    offline: str,
    online: str,
    configs: Mapping[str, Path],
    overrides: Mapping[str, tuple[str, ...]],
    where: str,
) -> None:
    """Refuse ``offline_from_online`` where ``online``'s fit does not begin with ``offline``'s:
    a setting outside the online stage that differs, or an offline run length other than the
    online config's ``online.start_epoch``."""
    fix = "make them agree or set offline_from_online: false"
    if overrides[offline] != overrides[online]:
        raise ConfigError(
            f"{where}: offline_from_online needs the same overrides for {offline} and {online}: "
            f"{fix}"
        )
    for key in overrides[offline][::2]:
        # The same value would end the offline fit and the online fit's offline stage apart.
        if key.removeprefix("--").startswith(STAGE_LENGTH_KEYS):
            raise ConfigError(
                f"{where}: offline_from_online: the overrides of {offline} and {online} set "
                f"{key.removeprefix('--')}, where their configs decide where the offline stage "
                "ends: set it in the configs or set offline_from_online: false"
            )
    own, other = (_leaves(load_yaml(configs[m])) for m in (offline, online))
    for key in sorted(own.keys() | other.keys()):
        if key.startswith(OWN_KEYS) or (key not in own and key.startswith(ONLINE_STAGE_KEYS)):
            continue
        if own.get(key) != other.get(key):
            raise ConfigError(
                f"{where}: offline_from_online: {key} is {own.get(key)!r} in {configs[offline]} "
                f"but {other.get(key)!r} in {configs[online]}: {fix}"
            )
    epochs, start = own.get("trainer.max_epochs"), other.get("online.start_epoch")
    if epochs != start:
        raise ConfigError(
            f"{where}: offline_from_online: {configs[offline]} trains {epochs} epochs, but the "
            f"online stage of {configs[online]} starts at epoch {start}: {fix}"
        )


def _leaves(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping's values by dotted key (an empty mapping is a value)."""
    leaves: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping) and value:
            leaves |= _leaves(value, f"{prefix}{key}.")
        else:
            leaves[f"{prefix}{key}"] = value
    return leaves


def _categories(value: tuple[str, ...] | None, dataset: Path, where: str) -> tuple[str, ...]:
    try:
        manifest = read_manifest(dataset)
    except DatasetError as error:
        raise ConfigError(f"{where}: {error}{_build_hint(dataset)}") from None
    available = tuple(manifest["world"]["categories"])
    if value is None:
        return available
    absent = [name for name in value if name not in available]
    if absent:
        raise ConfigError(
            f"{where}: category {absent[0]!r} is not in dataset {dataset}: use "
            f"{', '.join(available)}"
        )
    return value


def _build_hint(dataset: Path) -> str:
    world = _CHECKOUT / "configs" / "world" / f"{dataset.name}.yaml"
    if not world.is_file():
        return ""
    return f" (for this preset: activeview dataset build --world {world} --out {dataset})"


def _configs(value: Mapping[str, str], trained: Sequence[str], where: str) -> dict[str, Path]:
    for method in value:
        if method not in LEARNED_METHODS:
            raise ConfigError(
                f"{where}: configs names {method!r}, which is not a trained method: "
                f"use {', '.join(LEARNED_METHODS)}"
            )
    configs = {}
    for method in trained:
        default = EXPERIMENT_DIR / f"{method.replace('-', '_')}.yaml"
        config = _shipped(Path(value.get(method, default)))
        if not config.is_file():
            raise ConfigError(
                f"{where}: the experiment config {config} of {method} does not exist: "
                f"set configs.{method} to an experiment YAML (run from the repository root)"
            )
        declared = _config_method(config)
        if declared != method:
            raise ConfigError(
                f"{where}: {config} trains method {declared!r}, not {method!r}: "
                f"set configs.{method} to a config of {method}"
            )
        configs[method] = config
    return configs


def _shipped(path: Path) -> Path:
    """A relative path in the working directory, else in the source checkout (its configs/)."""
    if path.is_absolute() or path.exists() or not (_CHECKOUT / path).exists():
        return path
    return _CHECKOUT / path


def _config_method(config: Path) -> str | None:
    model = load_yaml(config).get("model") or {}
    return (model.get("init_args") or {}).get("method")


def _overrides(
    value: Mapping[str, Mapping[str, Any]], trained: Sequence[str], where: str
) -> dict[str, tuple[str, ...]]:
    for method, changes in value.items():
        if method != ALL_METHODS and method not in LEARNED_METHODS:
            raise ConfigError(
                f"{where}: overrides names {method!r}: use {ALL_METHODS!r} or a trained "
                f"method ({', '.join(LEARNED_METHODS)})"
            )
        for key in changes:
            if key.startswith(PROTOCOL_KEYS):
                raise ConfigError(
                    f"{where}: overrides.{method} sets {key}, which the preset sets for every "
                    "run (dataset, categories, seeds, evaluation, experiment, tracking_root)"
                )
    common = fit_args(value.get(ALL_METHODS) or {})
    return {m: common + fit_args(value.get(m) or {}) for m in trained}


def fit_args(changes: Mapping[str, Any]) -> tuple[str, ...]:
    """``{"trainer.max_epochs": 3}`` as ``("--trainer.max_epochs", "3")``."""
    args: list[str] = []
    for key, value in changes.items():
        args += [f"--{key}", _arg_value(value)]
    return tuple(args)


def _arg_value(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | dict):
        return json.dumps(value)
    return str(value)


# --- Planning -----------------------------------------------------------------------------------


def plan_runs(preset: Preset, dataset: Path | None = None) -> list[PlannedRun]:
    """Every run of the preset, Table I's first, each once (the ablation's full-observation
    variant is usually Table I's run of the method). ``dataset`` replaces the preset's path in
    the fit arguments (e.g. made absolute)."""
    dataset = preset.dataset if dataset is None else dataset
    stages = dict(offline_stage_pairs(preset.methods)) if preset.offline_from_online else {}
    runs: dict[tuple[str, str, int, str], PlannedRun] = {}
    variants: list[tuple[str, str | None]] = [(m, None) for m in preset.methods]
    variants += [(preset.ablation_method, v) for v in preset.ablation]
    for method, variant in variants:
        for category in preset.categories:
            for seed in preset.seeds:
                if method in stages and variant is None:
                    source = _planned(preset, stages[method], None, category, seed, dataset)
                    run = PlannedRun(method, category, seed, source.observation, source=source)
                else:
                    run = _planned(preset, method, variant, category, seed, dataset)
                runs.setdefault(run.key, run)
    return list(runs.values())


def gradient_updates(run: PlannedRun) -> int:
    """The gradient updates of a planned fit: ``trainer.max_epochs`` x ``data.steps_per_epoch``
    as its config and then its arguments set them (unbounded epochs count as the most).

    A sitting starts its fits in decreasing order of this after a preset's ``start_first``
    (:func:`start_order`).
    """
    assert run.config is not None
    config = load_yaml(run.config)
    defaults = inspect.signature(TrajectoryDataModule).parameters
    values = {
        "--trainer.max_epochs": (config.get("trainer") or {}).get("max_epochs", 1),
        "--data.steps_per_epoch": (config.get("data") or {}).get(
            "steps_per_epoch", defaults["steps_per_epoch"].default
        ),
    }
    for key, value in zip(run.args[::2], run.args[1::2], strict=False):
        if key in values:
            values[key] = value
    epochs, steps = (int(value) for value in values.values())
    return sys.maxsize if epochs < 0 else epochs * steps


def start_order(fits: Sequence[PlannedRun], first: Sequence[str]) -> list[PlannedRun]:
    """The order a sitting starts ``fits`` in: the methods of ``first`` in that order, then the
    rest with the most gradient updates first, so that short fits fill the sitting's end
    instead of a long one running on alone."""
    rank = {method: index for index, method in enumerate(first)}
    return sorted(fits, key=lambda run: (rank.get(run.method, len(rank)), -gradient_updates(run)))


def _planned(
    preset: Preset, method: str, variant: str | None, category: str, seed: int, dataset: Path
) -> PlannedRun:
    if method in REFERENCE_POLICIES:
        return PlannedRun(method, category, seed, REFERENCE_OBSERVATION[method])
    config = preset.configs[method]
    turned_off = variant_args(variant or "rgb+depth")
    overrides = preset.overrides.get(method, ())
    evaluation = preset.evaluation
    # The protocol comes last, so no override can change what identifies or evaluates a run.
    args = (
        *overrides,
        *turned_off,
        *("--data.dataset", str(dataset)),
        *("--data.categories", json.dumps([category])),
        *("--seed_everything", str(seed)),
        *("--evaluation.split", evaluation.split),
        *("--evaluation.heldout", str(evaluation.heldout).lower()),
        *("--evaluation.episodes", str(evaluation.episodes)),
        *("--evaluation.seed", str(evaluation.seed + seed)),
        *("--evaluation.offline_stage", str(evaluation.offline_stage).lower()),
    )
    # The fit whose offline stage gives an offline method's rows evaluates that stage too.
    sources = dict(offline_stage_pairs(preset.methods)).values()
    if preset.offline_from_online and variant is None and method in sources:
        args += ("--evaluation.offline_best", "true")
    observation = observation_tag(config, (*overrides, *turned_off))
    return PlannedRun(method, category, seed, observation, config, args)


def variant_args(variant: str) -> tuple[str, ...]:
    """The fit arguments that turn off the image encoders of an ablation variant."""
    return fit_args({f"{OBSERVATION_KEY}.{part}": None for part in VARIANT_OFF[variant]})


def table_observation(preset: Preset, method: str) -> str:
    """The observation tag of ``method``'s Table I runs."""
    if method in REFERENCE_OBSERVATION:
        return REFERENCE_OBSERVATION[method]
    return observation_tag(preset.configs[method], preset.overrides.get(method, ()))


def ablation_observation(preset: Preset, variant: str) -> str:
    """The observation tag of the ablation method's runs of ``variant``."""
    method = preset.ablation_method
    args = (*preset.overrides.get(method, ()), *variant_args(variant))
    return observation_tag(preset.configs[method], args)


def observation_tag(config: Path, args: Sequence[str]) -> str:
    """The observation tag a fit of ``config`` with ``args`` records (e.g. "depth+target+class").

    Reads the config's ``model.init_args.observation`` and the ``--...observation.<part>``
    arguments that change which parts are on or which backbone reads a view (``cached:...``).
    """
    model = load_yaml(config).get("model") or {}
    parts = dict((model.get("init_args") or {}).get("observation") or {})
    backbones = {
        name: part.get("backbone") for name, part in parts.items() if isinstance(part, dict)
    }
    prefix = f"--{OBSERVATION_KEY}."
    for key, value in zip(args[::2], args[1::2], strict=False):
        if not key.startswith(prefix):
            continue
        part, _, field_name = key[len(prefix) :].partition(".")
        if not field_name:
            parts[part] = None if value == "null" else value
        elif field_name == "backbone":
            backbones[part] = value
    on = {name: name not in parts or parts[name] is not None for name in ("rgb", "depth", "target")}

    def view(name: str) -> ImageEncoderConfig | None:
        if not on[name]:
            return None
        backbone = backbones.get(name)
        return ImageEncoderConfig(backbone=backbone) if backbone else ImageEncoderConfig()

    observation = ObservationConfig(
        rgb=view("rgb"),
        depth=view("depth"),
        target=TargetEncoderConfig() if on["target"] else None,
        target_class=str(parts.get("target_class", True)).lower() != "false",
    )
    return observation.name
