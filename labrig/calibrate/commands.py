"""CLI sub-commands of labrig.calibrate (registered by labrig.cli)."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
