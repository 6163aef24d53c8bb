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
from labrig.tracks import STATUS as S


class PostMixin:
    def _fill_gaps(self, n, cams, paws):
        """The gaps that frame n completes, for the paws of one side, and their 3D."""
        if self.p.fill_gap_frames <= 0:
            return
        for p in paws:
            filled = set()
            for c in cams:
                filled.update(fill_gap(self.run.xy, self.run.status, n, c, p,
                                       self.p.fill_gap_frames, self._gap_kinds))
            self._reconstruct_filled(sorted(filled), cams, p)

    def finish_run(self, n, start):
        """After the last tracked frame n (method full): the last gaps, then smoothing from ``start``."""
        if self.method != "full":
            return
        self._flush_gaps(n)
        start = max(start, self._smoothed_to)              # a second finish does not smooth twice
        self._smoothed_to = n + 1
        if self.p.smooth_window >= 3:
            changed = smooth_tracks(self.run.xy, self.run.status, self.p.smooth_window, start=start)
            ok = (S["detected"], S["corrected"], S["interpolated"])
            for side, cams in self.pairs.items():
                for p in self.side_paws[side]:
                    for f in np.flatnonzero(changed[:, cams, p].any(axis=1)):
                        if all(self.run.status[f, c, p] in ok for c in cams):
                            xyz = self._xyz_from(cams, list(self.run.xy[f, cams, p].astype(float)), None)
                            if np.all(np.isfinite(xyz)):
                                self.run.xyz[f, p] = xyz
                        self._errors(f, cams, p)

    def _flush_gaps(self, n):
        """At the last tracked frame n: fill the gaps a detection at n itself ends (no frame after)."""
        if self.p.fill_gap_frames <= 0 or n < 1:
            return
        for side, cams in self.pairs.items():
            for p in self.side_paws[side]:
                filled = set()
                for c in cams:
                    filled.update(fill_gap(self.run.xy, self.run.status, n, c, p, self.p.fill_gap_frames,
                                           self._gap_kinds, last=True))
                self._reconstruct_filled(sorted(filled), cams, p)

    def _reconstruct_filled(self, frames, cams, p):
        """3D of paw p at frames where gap filling left both cameras with a seen or interpolated point."""
        ok = (S["detected"], S["corrected"], S["interpolated"])
        for f in frames:
            if all(self.run.status[f, c, p] in ok for c in cams):
                xyz = self._xyz_from(cams, list(self.run.xy[f, cams, p].astype(float)), None)
                if np.all(np.isfinite(xyz)):
                    self.run.xyz[f, p] = xyz
