"""Write docs/tui-<screen>.svg: the end-to-end session at 80x24, one screenshot per screen.

    python -m tests.tui.make_screenshots [docs]
"""
from __future__ import annotations

import asyncio
import sys
import tempfile
from pathlib import Path

from tests.tui.conftest import small_config
from tests.tui.test_end_to_end import _record_calibrate_track_correct_retrack


def main(out: str = "docs") -> int:
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def shoot(app, name):
        written.append(app.save_screenshot(filename=f"tui-{name}.svg", path=str(out_dir)))

    with tempfile.TemporaryDirectory() as tmp:
        asyncio.run(_record_calibrate_track_correct_retrack(small_config(Path(tmp) / "data"), size=(80, 24),
                                                            shoot=shoot, live_preview=True))
    print("\n".join(written))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
