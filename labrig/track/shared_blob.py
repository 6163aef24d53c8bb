"""Which paw of a side owns a blob both of its paws take (labrig.track.resolve.SideResolver, ``shared_blob_px``).

One blob for the side's two paws is one paw's. It is contested when a paw's pair runs through its mate's best
candidate in both cameras while the mate found no pair, or when both pairs take one point in a camera. Traced on
tuning white-grey-fast seed 4, frame 15: the right hind paw lands just in front of the front paw and both paws'
candidates are its blob in both cameras; the hind paw's prediction had drifted across the belt (a pair through
the merged blob's tip at frame 14), so its pairs there were "nearer the front paw's prediction" and it found
none, the front paw's pair took the blob, and the front track then stayed on the hind paw. A side camera's pair
fixes the world Y of a point well: the blob is the paw's whose lateral reference is nearer the pair's Y (a lost
paw always yields to its tracked mate). The other loses those candidates and chooses again; the owner, if it had
no pair, chooses with its mate's prediction left out of its rivals.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from labrig.track.detect import Candidates

if TYPE_CHECKING:
    from labrig.track.resolve import SideResolver


def settle_shared_blob(res: SideResolver, cams: list[int], front: int, hind: int, cands: dict, ctx: dict,
                       colliding: dict[int, bool], choice: dict) -> None:
    """Give a blob both paws of the side took to its owner: ``cands`` loses the other paw's candidates there
    and ``choice`` (paw -> PairChoice or None) is chosen again for both paws (in place)."""
    tol = res.params.shared_blob_px
    assert tol is not None                      # the caller checks that the rule is on
    for paw, mate in ((front, hind), (hind, front)):
        got = choice[paw]
        if got is None:
            continue
        pts = _pair_uv(cands, cams, paw, got)
        best = [cands[cam, mate].uv[0] if cands[cam, mate] is not None and cands[cam, mate].n else None
                for cam in cams]
        on_mate = [b is not None and np.hypot(*(p - b)) <= tol for p, b in zip(pts, best)]
        mine = choice[mate]
        if mine is not None:       # both have pairs: contested where they take one point
            on_mate = [np.hypot(*(p - q)) <= tol for p, q in zip(pts, _pair_uv(cands, cams, mate, mine))]
            if not any(on_mate):
                continue
        elif not all(on_mate):
            continue
        if res.searching(paw) != res.searching(mate):
            owner = mate if res.searching(paw) else paw
        else:
            g_p, g_m = res.lateral.gate(paw), res.lateral.gate(mate)
            if g_p is None or g_m is None:
                continue
            y = float(got.xyz[1])
            owner = mate if abs(y - g_m[0]) < abs(y - g_p[0]) else paw
        if owner == paw:
            continue
        for k, cam in enumerate(cams):
            if on_mate[k]:
                _drop_near(cands, cam, paw, pts[k], tol)
        if mine is None:
            c = ctx[mate]
            choice[mate] = res.choose(cams, mate, cands, dataclasses.replace(c, rest=(None, c.rest[1])),
                                       colliding)
        mine = choice[mate]
        choice[paw] = res.choose(cams, paw, cands, ctx[paw], colliding,
                                  exclude=(mine.xyz,) if mine is not None else ())
        return


def _pair_uv(cands: dict, cams: list[int], paw: int, pair) -> list[np.ndarray]:
    """The 2D points of a paw's chosen pair (candidate i in the first camera, j in the second)."""
    return [cands[cams[0], paw].uv[pair.i], cands[cams[1], paw].uv[pair.j]]


def _drop_near(cands: dict, cam: int, paw: int, uv: np.ndarray, tol: float) -> None:
    """cands[cam, paw] without its candidates within tol px of uv (a missing frame stays None)."""
    cd = cands[cam, paw]
    if cd is None or not cd.n:
        return
    keep = np.hypot(cd.uv[:, 0] - uv[0], cd.uv[:, 1] - uv[1]) > tol
    if not keep.all():
        cands[cam, paw] = Candidates(cd.uv[keep], cd.score[keep], cd.colour[keep])
