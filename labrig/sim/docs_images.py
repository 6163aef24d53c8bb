"""Regenerate the simulated-rig pictures in docs/ (one frame per camera and a calibration image).

    python -m labrig.sim.docs_images [DOCS_DIR]

The frames are the cameras' Bayer output debayered, as the pipeline sees them.
Frame 166 of seed 0 shows a type II collision in cam1 and cam2 and a hidden
paw in cam2 (see that trial's events.csv).
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2

from labrig.sim.rig import SimRig

FRAME = 166


def write(docs: Path) -> list[Path]:
    from labrig.bayer import debayer
    rig = SimRig(seed=0, n_frames=1000)
    docs.mkdir(parents=True, exist_ok=True)
    out = []
    for c, name in enumerate(rig.camera_names):
        p = docs / f"sim-{name}.png"
        cv2.imwrite(str(p), cv2.cvtColor(debayer(rig.render_bayer(c, FRAME), rig.bayer), cv2.COLOR_RGB2BGR))
        out.append(p)
    p = docs / "sim-calibration-cam1.png"
    cv2.imwrite(str(p), cv2.cvtColor(debayer(rig.render_calibration(0), rig.bayer), cv2.COLOR_RGB2BGR))
    out.append(p)
    return out


if __name__ == "__main__":
    for p in write(Path(sys.argv[1] if len(sys.argv) > 1 else "docs")):
        print(p)
