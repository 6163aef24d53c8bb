"""ConfirmDialog: a yes/no question that says what will happen; y confirms, n or Escape keeps things as they are."""
from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Static


class ConfirmDialog(ModalScreen[bool]):
    """Dismisses with True (y / the confirm button) or False (n, Escape, the other button)."""

    DEFAULT_CSS = """
    ConfirmDialog { align: center middle; }
    ConfirmDialog > Vertical { width: 70; max-width: 100%; height: auto; max-height: 90%;
                               border: thick $warning; background: $surface; padding: 0 1; }
    ConfirmDialog #question { text-style: bold; }
    ConfirmDialog #consequence { margin: 1 0; }
    ConfirmDialog Horizontal { height: auto; }
    ConfirmDialog Button { margin: 0 1; }
    """
    BINDINGS = [Binding("y", "answer(True)", "Yes"), Binding("n,escape", "answer(False)", "No")]

    def __init__(self, question: str, consequence: str, yes: str = "Yes (y)", no: str = "No (n / esc)") -> None:
        super().__init__()
        self.question, self.consequence, self.yes, self.no = question, consequence, yes, no

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(self.question, id="question", markup=False)
            yield Static(self.consequence, id="consequence", markup=False)
            with Horizontal():
                yield Button(self.yes, variant="warning", id="yes")
                yield Button(self.no, variant="primary", id="no")

    def on_mount(self) -> None:
        self.query_one("#no", Button).focus()       # enter keeps things as they are

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)
