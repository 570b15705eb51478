"""The training precision a machine runs fast: bf16 autocast only where the CPU has bf16 units.

The cached-feature recipes train under ``bf16-mixed``, which halves a step on a CPU with
AVX512-BF16 or AMX. A CPU without them (AVX2 only) emulates bf16 and runs the same step far
slower than float32, so there a bf16 precision falls back to ``32-true``, with a warning and
the precision used recorded on the run (``trainer_precision``).
"""

from __future__ import annotations

import logging

import torch

logger = logging.getLogger(__name__)

FALLBACK = "32-true"


def native_cpu_bf16() -> bool:
    """Whether oneDNN computes bf16 natively on this CPU (AVX512-BF16 or AMX)."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def trains_on_cpu(accelerator: object) -> bool:
    """Whether Lightning's ``accelerator`` setting resolves to the CPU on this machine."""
    name = str(accelerator or "auto")
    return name == "cpu" or (name == "auto" and not torch.cuda.is_available())


def resolve_precision(precision: object, on_cpu: bool, native_bf16: bool) -> str:
    """``precision`` as Lightning should run it: a bf16 one becomes ``32-true`` on a CPU
    without bf16 units, anything else is kept."""
    name = str(precision) if precision is not None else FALLBACK
    if name.startswith("bf16") and on_cpu and not native_bf16:
        logger.warning(
            "trainer.precision=%s: this CPU has no bf16 units (AVX512-BF16 or AMX), where bf16 "
            "is emulated, far slower than float32; training in %s instead",
            name,
            FALLBACK,
        )
        return FALLBACK
    return name
