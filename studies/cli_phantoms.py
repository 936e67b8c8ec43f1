"""``wrist-bioz phantom`` and ``wrist-bioz impedance``: wrist phantoms and their electrode
impedances (subcommands registered on the main parser)."""
from __future__ import annotations


def add_commands(sub) -> None:
    """Register this module's subcommands on ``sub`` (argparse subparsers)."""
