"""Track screen (being written)."""
from __future__ import annotations

from labrig.tui.screens.base import AreaScreen


class TrackScreen(AreaScreen):
    AREA = "Track"
