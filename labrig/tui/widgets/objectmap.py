"""The Calibrate screen's numbered map of the Lego object, as a camera sees it (text, one span per id)."""
from __future__ import annotations

import numpy as np
from rich.text import Text


def object_map(obj: np.ndarray | None, current: int, named: np.ndarray, side: str = "right",
               width: int = 72, height: int = 7) -> Text:
    """A numbered map of the object from the side a camera films it (x along, z up; the
    left-side cameras see x mirrored): the current id reversed, named ids green."""
    if obj is None:
        return Text("")
    x = obj[:, 0] if side == "right" else -obj[:, 0]
    z = obj[:, 2]
    cols = np.rint((x - x.min()) / max(np.ptp(x), 1e-9) * (width - 3)).astype(int)
    rows = np.rint((z.max() - z) / max(np.ptp(z), 1e-9) * (height - 1)).astype(int)
    grid: list[list[tuple[str, str, int]]] = [[(" ", "", -1)] * width for _ in range(height)]
    for m in np.argsort(obj[:, 1] if side == "right" else -obj[:, 1])[::-1]:   # near markers win
        label = str(m + 1)
        style = "reverse bold" if m == current else ("green" if np.isfinite(named[m, 0]) else "")
        for k, ch in enumerate(label):
            c = min(width - 1, cols[m] + k)
            grid[rows[m]][c] = (ch, style, int(m))
    text = Text()
    for r, line in enumerate(grid):
        k = 0
        while k < len(line):                      # one run per label, so each id is one span
            j = k
            while j + 1 < len(line) and line[j + 1][2] == line[k][2] and line[k][2] >= 0:
                j += 1
            text.append("".join(ch for ch, _, _ in line[k:j + 1]), line[k][1])
            k = j + 1
        if r < height - 1:
            text.append("\n")
    return text
