"""One camera's markers while labrig.calibrate.finding names them: where each is, and why not.

Why this module exists: the finder's steps (the seeds' snap, their checks, the grow rounds,
the drop of inconsistent finds) all change the same four per-marker facts together: the
centre uv, the outline's radius, the status, and whether the centre is a lit-ball model's.
Kept in one object, the finder's functions take one argument and the rule of what a marker
is lives here: a marker is either known (finite uv; a ball's finite radius unless it is a
seed kept at its click) or unknown (uv and radius NaN) with a status saying why.

A marker that is not a ball found (a seed kept at its click, a marker dropped) has no radius
and no lit-ball model's centre. labrig.calibrate.outliers.reject_unsupported is given uv and
status only, so :meth:`Markers.settle` clears the radius of the markers it rejects before the
finder reports them.
"""
from __future__ import annotations

import dataclasses

import numpy as np

BALL_STATUSES = ("found", "marked+snapped")
"""The statuses of markers whose centre is a ball found in the image (not a click)."""


@dataclasses.dataclass
class Markers:
    """The per-marker state of one camera: uv (M, 2) px, NaN = unknown; radius (M,) px of the
    ball found, NaN where none; status (M,) the finder's word for each; by_model (M,) bool, set
    where the centre is the lit-ball model's (labrig.calibrate.shading), not the outline's;
    all_round (M,) bool, set where the ball's outline was found all round
    (labrig.calibrate.ball_finder.Ball.all_round)."""

    uv: np.ndarray
    radius: np.ndarray
    status: list[str]
    by_model: np.ndarray
    all_round: np.ndarray

    @classmethod
    def unknown(cls, n: int, status: str = "no ball found") -> Markers:
        """n markers, none known yet."""
        return cls(np.full((n, 2), np.nan), np.full(n, np.nan), [status] * n, np.zeros(n, bool), np.zeros(n, bool))

    def __len__(self) -> int:
        return len(self.status)

    def copy(self) -> Markers:
        """An independent copy (a second search from the same seeds)."""
        return Markers(self.uv.copy(), self.radius.copy(), list(self.status), self.by_model.copy(), self.all_round.copy())

    def known(self) -> np.ndarray:
        """(M,) bool: the markers with a position (a ball found, or a seed kept at its click)."""
        return np.all(np.isfinite(self.uv), axis=1)

    def n_known(self) -> int:
        return int(self.known().sum())

    def is_known(self, m: int) -> bool:
        return bool(np.all(np.isfinite(self.uv[m])))

    def balls(self) -> np.ndarray:
        """(M,) bool: the markers whose centre is a ball found ("found", "marked+snapped")."""
        return np.array([s in BALL_STATUSES for s in self.status])

    def with_status(self, which) -> list[int]:
        """The markers whose status is one of which, in order."""
        return [m for m, s in enumerate(self.status) if s in which]

    def without(self, m: int) -> np.ndarray:
        """A copy of uv with marker m unknown (the other markers' view of it)."""
        others = self.uv.copy()
        others[m] = np.nan
        return others

    def set_found(self, m: int, ball, status: str) -> None:
        """Marker m is the ball found (a labrig.calibrate.ball_finder result: centre, radius, by_model, all_round)."""
        self.uv[m], self.radius[m], self.status[m], self.by_model[m] = ball.centre, ball.radius, status, ball.by_model
        self.all_round[m] = ball.all_round

    def set_clicked(self, m: int, click) -> None:
        """Seed m stays where it was clicked ("marked"): no ball, so no radius and no model's centre."""
        self.uv[m], self.radius[m], self.status[m], self.by_model[m] = click, np.nan, "marked", False
        self.all_round[m] = False

    def drop(self, m: int, status: str) -> None:
        """Marker m is not used, for the reason status: its position and radius are unknown."""
        self.uv[m], self.radius[m], self.status[m], self.by_model[m] = np.nan, np.nan, status, False
        self.all_round[m] = False

    def settle(self) -> None:
        """After a step that set uv only (leave-one-out's rejection): an unknown marker has no radius
        and no model's centre."""
        unknown = ~self.known()
        self.radius[unknown] = np.nan
        self.by_model[unknown] = False
        self.all_round[unknown] = False
