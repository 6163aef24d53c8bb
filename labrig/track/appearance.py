"""The paw's and the background's colours learned per trial, from the init clicks (issue 12, part 4).

Why: fixed colour tolerances (``hue_tol``, ``red_tol``, ``tip_hue_tol``, ...)
suit the scene they were chosen on. A belt whose hue is near the paw's, pale
paws on white fur or a dark belt change which pixels a constant admits. Here
the trial's own pixels decide: at each init click the paw's region is grown
from the clicked pixel in a colour space (:func:`colour_space`) by the
distance to the region's own statistics (:func:`click_region`); the regions
of all clicks give the paw's colour distribution (mean and covariance), and
the pixels around them that are not paw give the background's. Every
threshold is then in units of that distribution (a Mahalanobis distance) and
chosen where paw and background pixels are best told apart
(:func:`learn`):

* ``pixel_max``: a pixel is the paw's (the tip's outline, the blob cut) when
  its distance is at most this;
* ``superpixel_max``: a superpixel is a candidate (the detection gate) when
  its mean colour's distance is at most this;
* ``length_px``: the paw's length per camera (the extent of its clicked
  region), which bounds a blob so a paw touching another pink thing is not
  merged with it.

The colour space is (red - green, green - blue, brightness) of the median
filtered image: pink and pale skin differ from fur, legs and belts mostly in
the first two, and shading changes all three together, which the covariance
learns from the clicked paws.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

NOISE_DN = 3.0           # floor of each axis' spread (sensor noise after the median filter), DN
GROW = 3.5               # a click's region grows over pixels this near its own statistics
THRESHOLDS = np.linspace(1.5, 10.0, 69)


def colour_space(r: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) float64 (red - green, green - blue, brightness) of channel arrays."""
    r = np.asarray(r, np.float64); g = np.asarray(g, np.float64); b = np.asarray(b, np.float64)
    return np.stack([r - g, g - b, (r + g + b) / 3.0], axis=-1)


def _stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and inverse covariance (with the noise floor) of (N, 3) samples."""
    mu = x.mean(axis=0)
    cov = np.cov(x.T) if x.shape[0] > 3 else np.zeros((3, 3))
    cov = cov + np.eye(3) * NOISE_DN ** 2
    return mu, np.linalg.inv(cov)


def mahalanobis(x: np.ndarray, mu: np.ndarray, icov: np.ndarray) -> np.ndarray:
    d = x - mu
    return np.sqrt(np.maximum(np.einsum("...i,ij,...j->...", d, icov, d), 0.0))


def click_region(x: np.ndarray, seed: tuple[int, int], iterations: int = 3) -> np.ndarray:
    """(H, W) bool: the 4-connected region around ``seed`` (row, col) of pixels like the region itself.

    Starts from the 3x3 pixels at the seed, grows over pixels within ``GROW``
    of the region's mean and covariance, re-estimates them from the region's
    core (the pixels within 2.5 of the previous statistics: a leaked edge does
    not widen the next step) and grows again.
    """
    H, W = x.shape[:2]
    sy, sx = seed
    core = x[max(0, sy - 1):sy + 2, max(0, sx - 1):sx + 2].reshape(-1, 3)
    core = core[np.linalg.norm(core - x[sy, sx], axis=1) <= 25.0]   # not the belt next to a paw's edge
    mu, icov = _stats(core)
    mask = np.zeros((H, W), bool); mask[sy, sx] = True
    for _ in range(iterations):
        ok = (mahalanobis(x, mu, icov) <= GROW).astype(np.uint8)
        ok[sy, sx] = 1
        _, comp = cv2.connectedComponents(ok, connectivity=4)
        mask = comp == comp[sy, sx]
        d = mahalanobis(x[mask], mu, icov)
        keep = x[mask][d <= 2.5]
        if keep.shape[0] < 4:
            break
        mu, icov = _stats(keep)
    return mask


@dataclasses.dataclass(frozen=True)
class Appearance:
    """The trial's paw colour model and the thresholds learned against its background."""
    mean: tuple[float, float, float]
    icov: tuple[tuple[float, float, float], ...]
    pixel_max: float
    superpixel_max: float
    length_px: dict[int, float]            # camera index -> the clicked paws' largest extent, px
    separation: float                      # share of paw and background pixels told apart at pixel_max
    spread: tuple[float, float, float] = (np.nan, np.nan, np.nan)   # (green, hue, red) std of the paw's pixels
    n_samples: int = 0                     # paw regions it was learned from (init clicks + confident detections)

    def feature_scales(self, k: float) -> tuple[float, ...]:
        """Scales of Eq. 3's eight features for the fusion (labrig.track.fusion.normalise): k spreads of
        the paw's colour for F1-F6, min-max (NaN) for the distances F7, F8."""
        g, h, r = self.spread
        return (k * g, k * g, k * h, k * h, k * r, k * r, np.nan, np.nan)

    def distance(self, r: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Mahalanobis distance to the paw's colour, of channel arrays of any (equal) shape."""
        L = self._factor
        r = np.asarray(r, np.float32); g = np.asarray(g, np.float32); b = np.asarray(b, np.float32)
        a0 = r - g - self.mean[0]
        a1 = g - b - self.mean[1]
        a2 = (r + g + b) * np.float32(1.0 / 3.0) - self.mean[2]
        q = np.zeros(a0.shape, np.float32)
        for j in range(3):               # |L^T (x - mu)|^2 with icov = L L^T
            t = a0 * L[0, j] + a1 * L[1, j] + a2 * L[2, j]
            q += t * t
        return np.sqrt(q)

    @property
    def _factor(self) -> np.ndarray:
        f = self.__dict__.get("_L")
        if f is None:
            f = np.linalg.cholesky(np.asarray(self.icov, np.float64)).astype(np.float32)
            object.__setattr__(self, "_L", f)
        return f

    def pixels(self, r: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(H, W) bool: the pixels coloured like the paw."""
        return self.distance(r, g, b) <= self.pixel_max

    def length(self, cam: int) -> float:
        return float(self.length_px.get(cam, max(self.length_px.values(), default=40.0)))

    def to_dict(self) -> dict:
        return {"mean": list(self.mean), "icov": [list(r) for r in self.icov], "pixel_max": self.pixel_max,
                "superpixel_max": self.superpixel_max, "length_px": {str(k): v for k, v in self.length_px.items()},
                "separation": self.separation, "spread": list(self.spread), "n_samples": self.n_samples}

    @classmethod
    def from_dict(cls, d: dict) -> "Appearance":
        return cls(tuple(d["mean"]), tuple(tuple(r) for r in d["icov"]), float(d["pixel_max"]),
                   float(d["superpixel_max"]), {int(k): float(v) for k, v in d["length_px"].items()},
                   float(d.get("separation", 1.0)), tuple(d.get("spread", (np.nan,) * 3)), int(d.get("n_samples", 0)))


@dataclasses.dataclass
class ClickSample:
    """One click's pixels: the paw's region and the background around it (colour-space rows)."""
    cam: int
    paw: np.ndarray          # (N, 3)
    background: np.ndarray   # (M, 3)
    extent_px: float         # the region's largest side


def sample(x: np.ndarray, region: np.ndarray, cam: int, others: np.ndarray | None = None) -> ClickSample:
    """A click's sample from the crop's colour-space image ``x`` and its paw ``region``.

    ``others``: pixels of anything else paw-like (other clicks' regions), left out of the background.
    """
    ring = cv2.dilate(region.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    bg = ~ring if others is None else ~ring & ~others
    ys, xs = np.nonzero(region)
    extent = float(max(xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)) if ys.size else 0.0
    return ClickSample(cam, x[region], x[bg], extent)


def _consensus(samples: list[ClickSample]) -> list[ClickSample]:
    """The samples whose colour agrees with most clicks' (an animal's four paws share one colour; a click
    beside a paw, or on a paw hidden by a leg, grows a region of something else)."""
    if len(samples) < 3:
        return samples
    med = np.array([np.median(s.paw, axis=0) for s in samples])
    centre = np.median(med, axis=0)
    spread = np.maximum(1.4826 * np.median(np.abs(med - centre), axis=0), 8.0)
    keep = [s for s, m in zip(samples, med) if np.all(np.abs(m - centre) <= 4.0 * spread)]
    return keep or samples


def learn(samples: list[ClickSample]) -> Appearance:
    """The trial's appearance from the init clicks' samples (regions too small to say anything are left out)."""
    good = [s for s in samples if s.paw.shape[0] >= 6]
    if not good:
        raise ValueError("no init click lies on a paw-sized region: cannot learn the paw's colour")
    good = _consensus(good)
    paw = np.concatenate([s.paw for s in good])
    # the paw's statistics from its core (a region's outline blends with the leg or belt)
    mu, icov = _stats(paw)
    core = paw[mahalanobis(paw, mu, icov) <= 3.0]
    mu, icov = _stats(core if core.shape[0] >= 6 else paw)
    d_paw = mahalanobis(paw, mu, icov)
    bg = np.concatenate([s.background for s in good])
    d_bg = mahalanobis(bg, mu, icov) if bg.size else np.full(1, np.inf)
    # threshold: fewest paw pixels rejected plus background pixels admitted (each as a share)
    miss = (d_paw[None, :] > THRESHOLDS[:, None]).mean(axis=1)
    admit = (d_bg[None, :] <= THRESHOLDS[:, None]).mean(axis=1)
    cost = miss + admit
    i = int(np.flatnonzero(cost <= cost.min() + 1e-9)[-1])       # the widest of the best
    t = float(THRESHOLDS[i])
    lengths: dict[int, float] = {}
    for s in good:
        lengths[s.cam] = max(lengths.get(s.cam, 0.0), s.extent_px)
    return Appearance(_three(mu), tuple(_three(row) for row in icov), t, 1.5 * t,
                      lengths, float(1.0 - cost[i] / 2.0), _ghr_spread(core if core.shape[0] >= 6 else paw), len(good))


def _three(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _ghr_spread(x: np.ndarray) -> tuple[float, float, float]:
    """(green, hue, red) standard deviations of colour-space samples (floored at the noise)."""
    g = x[:, 2] - (x[:, 0] - x[:, 1]) / 3.0
    r = g + x[:, 0]
    b = g - x[:, 1]
    rgb = np.clip(np.stack([r, g, b], axis=-1), 0, 255).astype(np.uint8)[:, None, :]
    hue = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[:, 0, 0].astype(np.float64)
    ang = hue * (2 * np.pi / 180.0)
    c = np.hypot(np.cos(ang).mean(), np.sin(ang).mean())
    hue_sd = float(np.sqrt(max(-2.0 * np.log(max(c, 1e-9)), 0.0)) * 180.0 / (2 * np.pi))
    return (max(float(g.std()), NOISE_DN), max(hue_sd, 1.0), max(float(r.std()), NOISE_DN))
