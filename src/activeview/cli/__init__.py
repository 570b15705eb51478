"""The ``activeview`` command line: one module per subcommand, wired together by ``main``.

Each subcommand module has ``add_arguments(subparsers)``; ``fit`` is a LightningCLI of its own
(its helpers in ``arguments``). Every command raises :class:`~activeview.utils.errors.UserError`
for what a user can fix, which ``main`` prints in one line. Nothing is imported here, so that
``python -m activeview.cli.main`` runs its module once.
"""

__all__ = ["arguments", "dataset", "detector", "evaluate", "fit", "main", "quickstart", "reproduce"]
