"""Review screen (being written)."""
from __future__ import annotations

from labrig.tui.screens.base import AreaScreen


class ReviewScreen(AreaScreen):
    AREA = "Review"
