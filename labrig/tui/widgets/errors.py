"""ErrorDialog: a device or file error shown with its cause chain, never a traceback.

Workers catch exceptions and hand them to ``LabrigApp.show_error``; this
modal lists the message and every chained cause (``raise ... from``) by
type and text, so the operator sees *why* (e.g. "DeviceTimeoutError:
triggerbox did not answer" caused by "SerialException: ... /dev/ttyACM0").
"""
from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Static

from labrig.errors import LabrigError


def cause_chain(exc: BaseException, limit: int = 6) -> list[str]:
    """'Type: message' for the exception and each cause or context below it."""
    out, seen = [], set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen and len(out) < limit:
        seen.add(id(e))
        out.append(f"{type(e).__name__}: {e}" if str(e) else type(e).__name__)
        e = e.__cause__ or (None if e.__suppress_context__ else e.__context__)
    return out


def is_bug(exc: BaseException) -> bool:
    """True for an error no user can fix (a bug in labrig): neither a LabrigError nor a file/OS error."""
    return not isinstance(exc, (LabrigError, OSError))


def error_title(exc: BaseException, doing: str = "") -> str:
    kind = "Device error" if "Device" in type(exc).__name__ else (
        "Internal error (a bug in labrig)" if is_bug(exc) else "Error")
    return f"{kind} while {doing}" if doing else kind


class ErrorDialog(ModalScreen[None]):
    """Modal with the error message and its causes; Enter/Escape closes it."""

    DEFAULT_CSS = """
    ErrorDialog { align: center middle; }
    ErrorDialog > Vertical { width: 76; max-width: 100%; height: auto; max-height: 90%;
                             border: thick $error; background: $surface; padding: 0 1; }
    ErrorDialog #title { text-style: bold; color: $error; }
    ErrorDialog .cause { color: $text-muted; }
    ErrorDialog Button { margin-top: 1; }
    """
    BINDINGS = [Binding("escape,enter", "close", "Close")]

    def __init__(self, exc: BaseException, doing: str = "", log_path=None) -> None:
        super().__init__()
        self.exc = exc
        self.title_text = error_title(exc, doing)
        self.lines = cause_chain(exc)
        self.log_path = log_path if is_bug(exc) else None

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(self.title_text, id="title")
            yield Static(self.lines[0], id="message", markup=False)
            for line in self.lines[1:]:
                yield Static("caused by " + line, classes="cause", markup=False)
            if self.log_path is not None:
                yield Static(f"The traceback is in {self.log_path}; please report it with that file.",
                             id="logpath", markup=False)
            yield Button("OK", variant="error", id="ok")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(None)

    def action_close(self) -> None:
        self.dismiss(None)
