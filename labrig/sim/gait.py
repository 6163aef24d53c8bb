"""Gait model of the simulated mouse: where the body and the four paws are in every frame.

Why this module exists: the tracker's difficulties (paper Sections 2.1-2.3)
come from how a mouse runs on a treadmill - stance paws carried backwards by
the belt, swing paws overtaking them, front paws tucked under the chest early
in swing, the animal drifting diagonally across the belt, sudden flicks. This
module produces that motion as pure numpy arrays from a seeded generator; no
drawing, no I/O.

Model (world mm, X running direction, Y towards the animal's left, Z up):

* belt speed v(t) varies smoothly within a trial between ``speed_range``
  (default 10-70 cm/s); the closed-loop treadmill keeps the animal near X=0,
  so the body wanders only a little in X, drifts diagonally in Y and yaws.
* stride frequency f = clip(2.5 + 9.5 v[m/s], 2, 10) Hz; duty factor
  d = clip(0.75 - 0.4 v, 0.45, 0.75); stride phase phi = integral of f.
* gait: lateral-sequence walk (phase offsets RF .75, RH .5, LF .25, LH 0) blended
  smoothly into a trot (RF=LH, LF=RH half a cycle later) as v rises past ~25-40 cm/s.
* paw i is in stance while frac(phi + o_i) < d; in stance it moves exactly with
  the belt (-v dt in X, resting on the belt); in swing it follows a minimum-jerk
  path from lift-off to the touchdown target (girdle + half the excursion
  ahead), lifted and tucked towards the midline (front paws more, and more
  at higher speed - which is when the front paw vanishes behind the chest).
* flicks: a few sudden fast paw movements per trial (the paper's "fast sudden
  movements"), added on top of the gait.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import PchipInterpolator


# Body-frame geometry, mm.
GIRDLE_X = np.array([24.0, -18.0, 24.0, -18.0])      # shoulder (front) / hip (hind) x per paw
REST_Y = np.array([-9.0, -11.0, 9.0, 11.0])          # lateral stance position per paw
PAW_HALF_HEIGHT = np.array([1.4, 1.6, 1.4, 1.6])     # paw centre height when on the belt
SWING_LIFT = np.array([7.5, 5.0, 7.5, 5.0])          # peak swing height above rest
SWING_TUCK = np.array([7.0, 2.0, 7.0, 2.0])          # inward tuck during swing
WALK_OFFSETS = np.array([0.75, 0.5, 0.25, 0.0])
TROT_OFFSETS = np.array([1.0, 0.5, 0.5, 0.0])
GALLOP_OFFSETS = np.array([0.6, 0.1, 0.5, 0.0])      # transverse gallop: front pair, then hind pair
GAITS = ("auto", "walk", "trot", "gallop")


@dataclasses.dataclass(frozen=True)
class GaitConfig:
    speed_range: tuple[float, float] = (100.0, 700.0)   # belt speed, mm/s
    speed_knot_s: float = 0.8                           # a new target speed every ... s
    drift_mm: float = 18.0                              # diagonal drift across the belt, +-mm
    wander_x_mm: float = 12.0
    yaw_deg: float = 6.0
    flicks_per_1000: float = 4.0
    flick_mm: tuple[float, float] = (10.0, 15.0)
    warmup_frames: int = 250
    horizon_frames: int = 1000     # trials up to this long are prefixes of one scene
    gait: str = "auto"             # auto: walk blending into trot with speed; walk | trot | gallop
    body_scale: float = 1.0        # girdle and lateral positions, swing height
    paw_half_height: tuple[float, ...] = tuple(PAW_HALF_HEIGHT)   # paw centre height on the belt, mm

    def __post_init__(self):
        lo, hi = self.speed_range
        if not 0 < lo <= hi:
            raise ValueError(f"speed_range must satisfy 0 < lo <= hi, got {self.speed_range}")
        if self.gait not in GAITS:
            raise ValueError(f"gait must be one of {', '.join(GAITS)}, got {self.gait!r}")
        if not 0.5 <= self.body_scale <= 2.0 or len(self.paw_half_height) != 4:
            raise ValueError("body_scale must be in 0.5..2 and paw_half_height 4 heights")


@dataclasses.dataclass
class Motion:
    """Per-frame state of the simulated animal and belt (F frames)."""
    t: np.ndarray             # (F,) s
    belt_speed: np.ndarray    # (F,) mm/s
    belt_offset: np.ndarray   # (F,) mm the belt surface has moved (in -X) since frame 0
    body_xy: np.ndarray       # (F, 2) mm
    yaw: np.ndarray           # (F,) rad, heading of the body (0 = +X)
    paws: np.ndarray          # (F, 4, 3) paw centre, mm (labrig.conventions.PAWS order)
    stance: np.ndarray        # (F, 4) bool
    trot: np.ndarray          # (F,) 0 = walk .. 1 = trot
    stride_hz: np.ndarray     # (F,)
    phase: np.ndarray         # (F,) stride phase, cycles (integral of stride_hz; drives the tail's wave)
    flicks: list              # [(frame, paw_index)]

    @property
    def n_frames(self) -> int:
        return self.t.shape[0]

    def at(self, f: float) -> "Motion":
        """The state at fractional frame f (linear interpolation), as a 1-frame Motion."""
        f0 = int(np.clip(np.floor(f), 0, self.n_frames - 1))
        f1 = min(f0 + 1, self.n_frames - 1)
        w = float(np.clip(f - f0, 0.0, 1.0))
        def lerp(a):
            return (a[f0] * (1 - w) + a[f1] * w)[None]
        return Motion(lerp(self.t), lerp(self.belt_speed), lerp(self.belt_offset), lerp(self.body_xy),
                      lerp(self.yaw), lerp(self.paws), self.stance[f0][None], lerp(self.trot),
                      lerp(self.stride_hz), lerp(self.phase), [])


def _smooth(rng, n, dt, knot_s, lo, hi):
    knots = max(2, int(np.ceil(n * dt / knot_s)) + 2)
    kt = np.arange(knots) * knot_s
    kv = rng.uniform(lo, hi, knots)
    return PchipInterpolator(kt, kv)(np.arange(n) * dt)


def _rot(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)   # (..., 2, 2)


def _min_jerk(s):
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def simulate_motion(rng: np.random.Generator, n_frames: int, rate_hz: float,
                    config: GaitConfig | None = None) -> Motion:
    """Run the gait model for ``n_frames`` frames at ``rate_hz`` (deterministic in rng).

    The motion is simulated over max(n_frames, config.horizon_frames) frames and
    cut, so a short trial is exactly the start of the default 1000-frame one.
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    kept = n_frames
    n_frames = max(n_frames, (config or GaitConfig()).horizon_frames)
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    cfg = config or GaitConfig()
    W = cfg.warmup_frames
    tail = int(np.ceil(0.5 * rate_hz))      # simulate past the end so a final swing is not cut short
    n = n_frames + W + tail
    dt = 1.0 / rate_hz
    lo, hi = cfg.speed_range
    v = np.clip(_smooth(rng, n, dt, cfg.speed_knot_s, lo, hi), lo, hi)   # PCHIP: no overshoot, clip is a guard
    vm = v / 1000.0
    freq = np.clip(2.5 + 9.5 * vm, 2.0, 10.0)
    duty = np.clip(0.75 - 0.4 * vm, 0.45, 0.75)
    if cfg.gait == "gallop":
        duty = np.clip(0.6 - 0.4 * vm, 0.3, 0.5)
    phi = np.cumsum(freq) * dt + rng.uniform()
    trot = np.clip((vm - 0.25) / 0.15, 0.0, 1.0)
    trot = trot * trot * (3 - 2 * trot)
    if cfg.gait in ("walk", "gallop"):
        trot = np.zeros_like(trot)
    elif cfg.gait == "trot":
        trot = np.ones_like(trot)
    walk = GALLOP_OFFSETS if cfg.gait == "gallop" else WALK_OFFSETS
    offsets = walk[None] * (1 - trot[:, None]) + TROT_OFFSETS[None] * trot[:, None]
    scale = cfg.body_scale
    girdle_x, rest_y, lift, tuck = GIRDLE_X * scale, REST_Y * scale, SWING_LIFT * scale, SWING_TUCK * scale
    half_h = np.asarray(cfg.paw_half_height, float)
    phase = np.mod(phi[:, None] + offsets, 1.0)
    stance = phase < duty[:, None]

    # Body: small X wander, diagonal drift in Y, yaw following the drift plus wander.
    sign = rng.choice([-1.0, 1.0])
    ramp = np.clip((np.arange(n) - W) / max(n_frames - 1, 1), 0.0, 1.0)   # drift across the kept frames
    y = sign * cfg.drift_mm * (2 * ramp - 1) + _smooth(rng, n, dt, 1.0, -3.0, 3.0)
    x = _smooth(rng, n, dt, 1.2, -cfg.wander_x_mm, cfg.wander_x_mm)
    vy = np.gradient(y, dt)
    yaw = np.arctan2(vy, v) + np.radians(_smooth(rng, n, dt, 0.9, -cfg.yaw_deg, cfg.yaw_deg))
    belt_step = v * dt
    Rz = _rot(yaw)                                           # (n, 2, 2)
    body = np.stack([x, y], -1)

    def girdle_target(k, p):
        excursion = duty[k] * v[k] / freq[k]
        local = np.array([girdle_x[p] + 0.5 * excursion, rest_y[p]])
        return body[k] + Rz[k] @ local

    paws = np.zeros((n, 4, 3))
    for p in range(4):
        pos = np.zeros((n, 3))
        start = girdle_target(0, p) - np.array([duty[0] * v[0] / freq[0] * phase[0, p] / duty[0], 0.0])
        pos[0] = [start[0], start[1], half_h[p]]
        k = 1
        while k < n:
            if stance[k, p]:
                pos[k] = pos[k - 1] - [belt_step[k], 0.0, 0.0]
                pos[k, 2] = half_h[p]
                k += 1
                continue
            b = k
            while b < n and not stance[b, p]:
                b += 1
            a0 = k - 1
            p0 = pos[a0].copy()
            tb = min(b, n - 1)
            tgt = girdle_target(tb, p)
            p1 = np.array([tgt[0], tgt[1], half_h[p]])
            span = b - a0
            gain = float(np.clip(0.3 + 1.2 * vm[tb], 0.4, 1.1))     # faster strides: higher, more tucked
            inward = -np.sign(rest_y[p]) * tuck[p] * gain
            left = Rz[tb] @ np.array([0.0, 1.0])
            for j in range(k, min(b, n)):
                s = (j - a0) / span
                m = _min_jerk(s)
                pos[j] = p0 + m * (p1 - p0)
                pos[j, 2] = half_h[p] + lift[p] * gain * np.sin(np.pi * s ** (0.7 if p in (0, 2) else 1.0))
                pos[j, :2] += inward * np.sin(np.pi * s) * left
            k = min(b, n)
        paws[:, p] = pos

    keep = slice(W, W + n_frames)
    paws = paws[keep]
    flicks = []
    n_flicks = max(1, int(round(cfg.flicks_per_1000 * n_frames / 1000.0))) if n_frames >= 40 else 0
    for i in range(n_flicks):
        lo_f = int(i * n_frames / n_flicks)
        hi_f = int((i + 1) * n_frames / n_flicks)
        f0 = int(rng.integers(min(lo_f + 5, hi_f - 1), max(lo_f + 6, hi_f - 12)))
        p = int(rng.integers(0, 4))
        amp = rng.uniform(*cfg.flick_mm)
        dur = int(rng.integers(5, 8))
        ks = np.arange(dur + 1)
        bump = np.sin(np.pi * ks / dur) ** 2
        fr = f0 + ks
        ok = fr < n_frames
        paws[fr[ok], p, 0] += amp * 0.8 * bump[ok]
        paws[fr[ok], p, 2] += amp * 0.6 * bump[ok]
        flicks.append((f0, p))

    keep = slice(W, W + kept)
    paws = paws[:kept]
    flicks = [(f0, p) for f0, p in flicks if f0 < kept]
    t = np.arange(kept) * dt
    offset = np.cumsum(belt_step[keep]) - belt_step[W]
    return Motion(t=t, belt_speed=v[keep], belt_offset=offset, body_xy=body[keep], yaw=yaw[keep],
                  paws=paws, stance=stance[keep], trot=trot[keep], stride_hz=freq[keep], phase=phi[keep], flicks=flicks)

