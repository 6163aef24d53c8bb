"""Help: the screens and their keys (also reachable from the command palette)."""
from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Markdown

HELP = """\
# labrig terminal UI

**1** Rig · **2** Record · **3** Calibrate · **4** Track · **5** Review ·
**ctrl+p** command palette · **?** help · **ctrl+q** quit.
Mouse: click buttons, rows and images; the wheel zooms images.

## Images
Arrows move the cursor (shift: 8x), **+**/**-** zoom at the cursor, **0** fits.
Filled dot: a paw seen by its own camera, a named marker. Hollow dot: a paw
remapped from the other side's camera, an unnamed detected ball.

## Rig
**c** connect / reconnect, **x** disconnect. Triggerbox version, rate and clock
residual; each camera's state and a decimated live preview.

## Record
Fill subject, session, trial, note and frames (or seconds, e.g. `4s`);
**ctrl+r** start, **escape** stop. Progress per camera, then saving, then the
summary; the next trial number is filled in.

## Calibrate
**[** / **]** camera, **n** / **b** next / previous marker id, **enter** (or a
click) names the detected ball nearest the cursor, **s** snaps the rest once 6
are named, **f** fits all cameras, **a** accepts and saves.

## Track
**enter** or **t** tracks the selected trial (from its init points), **c**
cancels, **r** reloads the list. The summary shows collisions resolved,
frames predicted and lost.

## Review
**,** / **.** step, **space** play, **g** go to frame, **n** next lost or
low-score frame, **[** / **]** camera, **p** paw, **enter** (or a click)
puts the selected paw at the cursor, **r** re-tracks forward from the
corrections, **w** saves as a new tracking run.
"""


class HelpScreen(ModalScreen[None]):
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll { width: 90%; height: 90%; border: thick $primary; background: $surface; }
    """
    BINDINGS = [Binding("escape,q,question_mark", "close", "Close")]

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Markdown(HELP)

    def action_close(self) -> None:
        self.dismiss(None)
