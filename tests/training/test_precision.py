"""bf16 precision falls back to float32 only on a CPU that would emulate it."""

import logging

import pytest
import torch

from activeview.training.precision import resolve_precision, trains_on_cpu


@pytest.mark.parametrize(
    ("precision", "on_cpu", "native", "expected"),
    [
        ("bf16-mixed", True, False, "32-true"),
        ("bf16-true", True, False, "32-true"),
        ("bf16-mixed", True, True, "bf16-mixed"),
        ("bf16-mixed", False, False, "bf16-mixed"),
        ("16-mixed", False, False, "16-mixed"),
        ("32-true", True, False, "32-true"),
        (None, True, True, "32-true"),
    ],
)
def test_only_bf16_on_a_cpu_without_bf16_units_changes(precision, on_cpu, native, expected):
    assert resolve_precision(precision, on_cpu, native) == expected


def test_the_fallback_is_announced(caplog):
    with caplog.at_level(logging.WARNING, logger="activeview.training.precision"):
        resolve_precision("bf16-mixed", on_cpu=True, native_bf16=False)
    (record,) = caplog.records
    assert "no bf16 units" in record.getMessage() and "32-true instead" in record.getMessage()


def test_the_accelerator_resolves_like_lightnings():
    assert trains_on_cpu("cpu") and not trains_on_cpu("gpu") and not trains_on_cpu("cuda")
    assert trains_on_cpu("auto") == (not torch.cuda.is_available())
    assert trains_on_cpu(None) == trains_on_cpu("auto")
