"""The ``activeview`` command line: one module per subcommand, wired together by ``main``.

Each subcommand module has ``add_arguments(subparsers)``; ``fit`` is a LightningCLI of its own
(its helpers in ``arguments``). Every command raises :class:`~activeview.utils.errors.UserError`
for what a user can fix, which ``main`` prints in one line.
"""

from activeview.cli.main import main

__all__ = ["main"]
