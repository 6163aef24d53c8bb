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
**ctrl+p** command palette (every action of the screen shown) · **?** or **F1**
help · **escape** leaves a field · **ctrl+q** quit (asks first when a recording
runs or work is unsaved, and says what happens to it).
Mouse: click buttons, rows and images; the wheel zooms images.

## Images
Arrows move the cursor (shift: 8x), **+**/**-** zoom at the cursor, **0** fits.
Filled dot: a paw seen by its own camera, a named marker. Hollow dot: a paw
remapped from the other side's camera or interpolated over a short gap, an
unnamed detected ball.

## Rig
**c** connect / reconnect, **x** disconnect, **l** live view on/off. Triggerbox
firmware, rate and clock residual; each camera's state and a decimated live
preview (software triggers at display rate; the recorder fills it during a trial).

## Record
Typing goes into the subject first; fill session, trial, note and frames (or
seconds, e.g. `4s`); **ctrl+r** starts. **ctrl+x** stops a running trial after
asking (the frames so far are saved, the trial is marked incomplete); escape
never stops it, and the form is locked while it runs. Arming, capture and
saving show elapsed and remaining time; the summary is read back from the
trial file; the next trial number is filled in.

## Calibrate
**o** loads the images: a folder of `<camera>.png` (and `lego_object.csv`), or,
with the field blank, the open rig (the simulator's object images, or one frame
per real camera). **[** / **]** camera, **n** / **b** next / previous marker id,
**enter** (or a click) names the detected ball nearest the cursor, **delete**
unnames, **s** snaps the rest once 6 are named, **f** fits all cameras (worst
markers in the table, flagged ones red), **a** accepts and saves the calibration
directory under DATA/calibration/.

## Track
**enter** or **t** tracks the selected trial from its init file
(`<trial>.init.csv`, placed on the Review screen), **c** cancels, **m** changes
the method (full, slic3d, slic2d), **k** attaches the accepted calibration,
**e** exports the latest run (space ticks the formats of `labrig export`, ctrl+e
writes them), **v** reviews the trial, **r** reloads, **/** filters the list
(every word must match the subject, session, trial or rig; enter returns to the
list). Columns go by importance: the trial with its rig, its problems, its
tracking. The summary counts the frames tracked with a paw in each status,
warns when remapped, predicted or interpolated frames exceed 20%, and says how
many frames need a look (**n** on Review).

## Review
**,** / **.** step, **space** play, **g** go to frame, **n** next frame needing
a look (a paw lost, remapped, predicted, scored worst or jumping), **[** / **]**
camera, **p** paw, **enter** (or a click) puts the selected paw at the cursor.
Before tracking this places the initial positions (both paws of each camera's
side) and **w** writes the init file; after tracking it is a correction, **r**
re-tracks forward from the first correction, **c** cancels the re-track, and
**w** saves the result as a new tracking run.

## Terminal graphics
`labrig tui --graphics` uses the terminal's graphics protocol (Kitty, Sixel)
when it has one (package textual-image); otherwise true-colour half blocks.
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
