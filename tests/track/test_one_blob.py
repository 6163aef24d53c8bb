"""One blob in both cameras for a side's two paws is one paw's (labrig.track.shared_blob, ``shared_blob_px``).

Found on the tuning family white-grey-fast (seed 4): at frames 14-16 the right hind paw lands just in front of
the right front paw (nearer the right cameras, hiding most of it in camera 1), and both paws' candidates are the
hind paw's blob in both cameras. The hind paw's 3D prediction had drifted across the belt (a pair through the
merged blob's tip at frame 14), so it found no pair and the front paw's pair took the blob; from frame 15 the
front track sat on the hind paw (16-70 px off its own tip) and followed it back along the belt. The blob goes
to the paw whose lateral reference is nearer the pair's world Y (the hind paw's, 2 mm against 4.5 mm).
(What is left on this trial: the front paw lifts off at frame 17 and hides in its first swing from frame 19;
its swing partner, the hind left paw, is rejected, as the tracked lift-off's height velocity is 1.5 mm per frame
from the partner's, over ``hidden_partner_mm``, and the front track is lost for ~35 frames.)
"""
import numpy as np

from .hidden import replay_start


def test_a_hind_paw_landing_in_front_of_its_front_paw_does_not_take_the_front_track():
    rig, run = replay_start("white-grey-fast", 4, 17)             # a tuning family and seed
    cams = [c for c in range(4) if rig.sides[c] == "right"]
    front, hind = 0, 1
    err = np.hypot(*(run.xy[14:17][:, cams, front] - rig.truth.uv[14:17][:, cams, front]).transpose(2, 0, 1))
    on_hind = np.hypot(*(run.xy[14:17][:, cams, front] - rig.truth.uv[14:17][:, cams, hind]).transpose(2, 0, 1))
    assert np.nanmax(err) < 15.0                  # frames 14-16 right (before: 16 px off at 15 and 16, then 37-69)
    assert np.nanmin(on_hind) > 10.0              # never on the hind paw's tip (before: 1-3 px from it)
