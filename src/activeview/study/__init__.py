"""Studies: reproduction presets, their runs as MLflow runs, and the paper's tables from them.

``presets`` reads and plans a preset (``configs/reproduce/*.yaml``), ``reproduce`` runs what
the experiment lacks and reads the reports back, ``results`` is the data model of the tables,
``tables`` builds Table I, Table II, Figure 3, the IQM and the comparison with ``paper``'s
published numbers.
"""

from activeview.study.presets import PlannedRun, Preset, load_preset, plan_runs
from activeview.study.reproduce import Summary, reproduce
from activeview.study.results import BootstrapConfig, Reproduction, RunResult, Table
from activeview.study.tables import write_tables

__all__ = [
    "BootstrapConfig",
    "PlannedRun",
    "Preset",
    "Reproduction",
    "RunResult",
    "Summary",
    "Table",
    "load_preset",
    "plan_runs",
    "reproduce",
    "write_tables",
]
