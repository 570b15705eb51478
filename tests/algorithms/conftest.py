"""Fixtures of the algorithm tests."""

import pytest

import activeview.cli.fit as fit_module


@pytest.fixture
def built(monkeypatch) -> list:
    """The LightningCLI objects ``fit`` builds, in order (trainer, model, datamodule)."""
    clis = []
    build = fit_module.build_cli

    def capture(args):
        clis.append(build(args))
        return clis[-1]

    monkeypatch.setattr(fit_module, "build_cli", capture)
    return clis
