"""What every area screen shares: header, footer, the simulated-rig banner, error reporting."""
from __future__ import annotations

from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Footer, Header, Static


class AreaScreen(Screen):
    """Base of the five area screens; subclasses implement ``body()``."""

    AREA = ""

    def compose(self) -> ComposeResult:
        yield Header(icon="≡")
        if self.app.simulated:
            yield Static(f"{self.AREA} · SIMULATED RIG (no hardware configured)", classes="banner", id="banner")
        else:
            yield Static(f"{self.AREA} · rig {self.app.config.rig_name}", classes="banner", id="banner")
        yield from self.body()
        yield Footer()

    def body(self) -> ComposeResult:
        yield from ()

    def fail(self, exc: BaseException, doing: str) -> None:
        """Report an error from a worker thread in the error dialog."""
        self.app.error_from_thread(exc, doing)
