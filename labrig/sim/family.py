"""Scene families of the simulated rig: what differs between labs, animals and days, drawn per seed.

Why this module exists: a tracker tuned on one rendered scene is measured on
the scene it was tuned on. A :class:`Family` names ranges of what a lab's
images vary in (fur colour, body and paw size and shape, skin tint, lighting
direction and strength, shadow, belt colour and texture, exposure blur,
sensor gain and noise, small camera pose changes, lens distortion, belt speed
and gait); :func:`draw_scene` draws one :class:`Scene` from a family and a
seed. The benchmark tunes on ``TUNING`` families and reports on ``HELD_OUT``
ones; ``legacy`` is the scene labrig's simulator rendered before families
(kept so older seeds and tests mean what they meant).

Every draw is deterministic in (family, seed).
"""
from __future__ import annotations

import dataclasses
import zlib

import numpy as np

Range = tuple[float, float]
RGB = tuple[int, int, int]

# Fur colours (RGB of the lit body) and their legs, per coat, from photographs' typical values.
COATS: dict[str, tuple[RGB, RGB]] = {
    "black": ((46, 40, 40), (58, 50, 50)),
    "brown": ((96, 66, 46), (80, 56, 42)),
    "agouti": ((122, 98, 72), (92, 74, 58)),
    "white": ((226, 222, 214), (214, 204, 198)),
}
BELTS: dict[str, RGB] = {"green": (104, 206, 64), "dark": (58, 62, 66), "blue": (60, 96, 170),
                         "grey": (128, 130, 128)}
GAITS = ("auto", "walk", "trot", "gallop")


@dataclasses.dataclass(frozen=True)
class Family:
    name: str
    coats: tuple[str, ...]
    belts: tuple[str, ...]
    speed_cm_s: Range
    gait: str = "auto"                       # auto: walk blending into trot with speed
    paw_tints: tuple[RGB, ...] = ((236, 148, 170),)   # skin of the paws (lit), one drawn per seed
    body_scale: Range = (1.0, 1.0)
    paw_scale: Range = (1.0, 1.0)            # paw size
    paw_aspect: Range = (1.0, 1.0)           # paw length / width relative to the default shape
    light_strength: Range = (0.0, 0.0)       # directional shading, fraction of brightness
    gain: Range = (1.0, 1.0)                 # exposure / sensor gain on the whole image
    shadow: Range = (0.35, 0.35)
    belt_contrast: Range = (1.0, 1.0)
    noise: Range = (2.0, 2.0)                # read noise sigma, DN
    blur: bool = False                       # exposure (motion) blur
    pose_deg: float = 0.0                    # camera pose change, degrees (each angle)
    pose_mm: float = 0.0                     # ... and mm (each axis)
    distortion: Range = (0.0, 0.0)           # |k1| of each camera's radial distortion
    lego_calibration: bool = False           # DLT from a simulated Lego calibration (else exact)
    role: str = "tuning"                     # tuning | held-out | legacy


@dataclasses.dataclass(frozen=True)
class Scene:
    """One draw of a family: everything the renderer, the gait and the cameras need."""
    family: str
    coat: str
    fur: RGB
    leg: RGB
    paw: RGB
    belt: str
    belt_rgb: RGB
    belt_contrast: float
    body_scale: float
    paw_scale: float
    paw_aspect: float
    light_dir: tuple[float, float]           # image direction the light comes from (unit)
    light_strength: float
    gain: float
    shadow: float
    noise: float
    blur: bool
    speed_mm_s: Range
    gait: str
    pose_deg: float
    pose_mm: float
    distortion: float
    lego_calibration: bool

    def describe(self) -> str:
        return (f"{self.family}: {self.coat} fur, {self.belt} belt, {self.gait} "
                f"{self.speed_mm_s[0] / 10:.0f}-{self.speed_mm_s[1] / 10:.0f} cm/s, body x{self.body_scale:.2f}, "
                f"paw x{self.paw_scale:.2f}, gain {self.gain:.2f}, noise {self.noise:.1f}"
                f"{', blur' if self.blur else ''}{', distortion' if self.distortion else ''}")


_PINKS = ((236, 148, 170), (228, 160, 168), (240, 170, 186), (222, 138, 150))
_PALE = ((238, 188, 190), (244, 200, 200), (232, 180, 186))
_COMMON = dict(body_scale=(0.85, 1.15), paw_scale=(0.8, 1.25), paw_aspect=(0.8, 1.25), light_strength=(0.0, 0.35),
               gain=(0.75, 1.25), shadow=(0.15, 0.5), belt_contrast=(0.6, 1.6), noise=(1.0, 4.0), pose_deg=2.0,
               pose_mm=4.0, distortion=(0.0, 0.04), lego_calibration=True)

FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("legacy", ("black",), ("green",), (10.0, 70.0), role="legacy"),
    # tuning families
    Family("black-green-walk", ("black",), ("green",), (10.0, 35.0), "walk", _PINKS, role="tuning", **_COMMON),
    Family("brown-green-trot", ("brown",), ("green",), (30.0, 60.0), "trot", _PINKS, role="tuning", **_COMMON),
    # tuning families for the appearance learned per trial (issue 12 part 4): pale paws on white fur, a dark belt
    Family("white-green-walk", ("white",), ("green",), (10.0, 35.0), "walk", _PALE, role="tuning", **_COMMON),
    Family("brown-dark-trot", ("brown",), ("dark",), (30.0, 60.0), "trot", _PINKS, role="tuning", **_COMMON),
    # a tuning family for white fur at speed: pale paws hidden behind a pale body, brighter exposures
    Family("white-grey-fast", ("white",), ("grey",), (40.0, 70.0), "trot", _PALE, role="tuning",
           **{**_COMMON, "gain": (0.9, 1.3)}),
    # a tuning family for the tip's bias at a gallop (issue 12 part 2): a held-out family gallops; fur and belt
    # differ from black-dark-gallop's
    Family("agouti-green-gallop", ("agouti",), ("green",), (50.0, 70.0), "gallop", _PINKS, role="tuning",
           **_COMMON),
    # a tuning family for exposure blur at 250 Hz (issue 12 part 2: the tip of a blurred paw; the truth is the
    # tip at the exposure's centre, the frame's instant, and the blur spans a quarter frame either side of it)
    Family("black-grey-blur", ("black",), ("grey",), (10.0, 70.0), "auto", _PINKS, role="tuning",
           **{**_COMMON, "blur": True, "distortion": (0.02, 0.05)}),
    # a tuning family for the gallop gait (issue 12, fast band): a held-out family gallops, so tuning needs one;
    # fur and belt differ from black-dark-gallop's
    Family("brown-grey-gallop", ("brown",), ("grey",), (50.0, 70.0), "gallop", _PINKS, role="tuning", **_COMMON),
    # a tuning family for the blurred paw's tip against brown fur (issue 12 part 2): behind a moving paw lies its
    # brown leg, in front of it a coloured belt, and the blur's ramp into the leg passes the paw's pixel test
    # further than the ramp into the belt (docs/tracking-history.md, sessions 10-11). The blur family
    # black-grey-blur (black fur, grey belt) does not show it; held-out brown-green-blur does, so tuning needs
    # brown fur, blur and a belt unlike fur
    # (blue: the one belt colour without a tuning family; fur and belt together differ from every held-out family)
    Family("brown-blue-blur", ("brown",), ("blue",), (10.0, 70.0), "auto", _PINKS, role="tuning",
           **{**_COMMON, "blur": True, "distortion": (0.02, 0.05)}),
    # held-out families: never used to choose a parameter
    Family("agouti-grey-walk", ("agouti",), ("grey",), (10.0, 35.0), "walk", _PINKS, role="held-out", **_COMMON),
    Family("white-blue-trot", ("white",), ("blue",), (30.0, 60.0), "trot", _PALE, role="held-out", **_COMMON),
    Family("black-dark-gallop", ("black",), ("dark",), (50.0, 70.0), "gallop", _PINKS, role="held-out", **_COMMON),
    Family("brown-green-blur", ("brown",), ("green",), (10.0, 70.0), "auto", _PINKS, role="held-out",
           **{**_COMMON, "blur": True, "distortion": (0.02, 0.05)}),
)}
TUNING = tuple(n for n, f in FAMILIES.items() if f.role == "tuning")
HELD_OUT = tuple(n for n, f in FAMILIES.items() if f.role == "held-out")


def family(name: str) -> Family:
    if name not in FAMILIES:
        raise ValueError(f"unknown scene family {name!r}; expected one of {', '.join(FAMILIES)}")
    return FAMILIES[name]


def draw_scene(name: str, seed: int) -> Scene:
    """The scene of ``seed`` in family ``name`` (deterministic)."""
    fam = family(name)
    rng = np.random.default_rng([zlib.crc32(fam.name.encode()), int(seed), 7])

    def u(r: Range) -> float:
        return float(r[0]) if r[0] == r[1] else float(rng.uniform(*r))

    coat = fam.coats[int(rng.integers(len(fam.coats)))]
    belt = fam.belts[int(rng.integers(len(fam.belts)))]
    fur, leg = COATS[coat]
    paw = fam.paw_tints[int(rng.integers(len(fam.paw_tints)))]
    ang = float(rng.uniform(0, 2 * np.pi))
    return Scene(family=fam.name, coat=coat, fur=fur, leg=leg, paw=tuple(int(x) for x in paw), belt=belt,
                 belt_rgb=BELTS[belt], belt_contrast=u(fam.belt_contrast), body_scale=u(fam.body_scale),
                 paw_scale=u(fam.paw_scale), paw_aspect=u(fam.paw_aspect),
                 light_dir=(float(np.cos(ang)), float(np.sin(ang))), light_strength=u(fam.light_strength),
                 gain=u(fam.gain), shadow=u(fam.shadow), noise=u(fam.noise), blur=fam.blur,
                 speed_mm_s=(10.0 * fam.speed_cm_s[0], 10.0 * fam.speed_cm_s[1]), gait=fam.gait,
                 pose_deg=fam.pose_deg, pose_mm=fam.pose_mm, distortion=u(fam.distortion),
                 lego_calibration=fam.lego_calibration)
