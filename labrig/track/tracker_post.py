"""After-the-fact work of method full on the run (a mixin of labrig.track.tracker._Tracker).

Gap filling as frames arrive (labrig.track.gaps, and the 3D of the filled
frames), and at the end of a run the last gaps and the smoothing of the 2D
tracks (labrig.track.smooth) with their 3D, residuals and reprojection errors
recomputed. Tracking is offline: a curve that knows where the paw reappeared,
or the frames after a detection, is a better estimate than the prediction.
"""
from __future__ import annotations

import numpy as np

from labrig.track.gaps import fill_gap
from labrig.track.smooth import smooth_tracks
from labrig.store.tracks import STATUS as S


class PostMixin:
    def _fill_gaps(self, n, cams, paws, last=False):
        """The gaps that frame n completes (``last``: also those it ends itself), for one side, and their 3D."""
        if self.p.fill_gap_frames <= 0:
            return
        for p in paws:
            filled = set()
            for c in cams:
                filled.update(fill_gap(self.run.xy, self.run.status, n, c, p,
                                       self.p.fill_gap_frames, self._gap_kinds, last=last))
            self._reconstruct(sorted(filled), cams, p)

    def finish_run(self, n, start):
        """After the last tracked frame n (method full): the last gaps, then smoothing from ``start``."""
        if self.method != "full":
            return
        for side, cams in self.pairs.items():            # no frame after n: the gaps n itself ends
            self._fill_gaps(n, cams, self.side_paws[side], last=True)
        start = max(start, self._smoothed_to)              # a second finish does not smooth twice
        self._smoothed_to = n + 1
        if self.p.smooth_window >= 3:
            changed = smooth_tracks(self.run.xy, self.run.status, self.p.smooth_window, start=start)
            for side, cams in self.pairs.items():
                for p in self.side_paws[side]:
                    frames = np.flatnonzero(changed[:, cams, p].any(axis=1))
                    self._reconstruct(frames, cams, p)
                    for f in frames:
                        self._errors(f, cams, p)

    def _reconstruct(self, frames, cams, p):
        """3D of paw p at frames where both cameras have a seen or interpolated point."""
        ok = (S["detected"], S["corrected"], S["interpolated"])
        for f in frames:
            if all(self.run.status[f, c, p] in ok for c in cams):
                xyz = self._xyz_from(cams, list(self.run.xy[f, cams, p].astype(float)), None)
                if np.all(np.isfinite(xyz)):
                    self.run.xyz[f, p] = xyz
