"""What every area screen shares: header, footer, the simulated-rig banner, errors, palette commands."""
from __future__ import annotations

from typing import Callable, Iterable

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

    def palette_commands(self) -> Iterable[tuple[str, str, Callable[[], object]]]:
        """Every action of this screen's key bindings, for the command palette: (title, help, callback)."""
        seen = set()
        for binding in self.BINDINGS:
            if not binding.description or binding.action in seen:
                continue
            seen.add(binding.action)
            key = binding.key_display or binding.key.split(",")[0]
            yield (f"{self.AREA}: {binding.description} ({key})", binding.tooltip or binding.description,
                   lambda a=binding.action: self.run_action(a))
