"""``wrist-bioz gsa`` and ``wrist-bioz dataset``: hemodynamic sensitivity analyses and
synthetic BP-resistance datasets (subcommands registered on the main parser)."""
from __future__ import annotations


def add_commands(sub) -> None:
    """Register this module's subcommands on ``sub`` (argparse subparsers)."""
