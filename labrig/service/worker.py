"""``labrig worker DATA``: the lab worker - every saved trial tracked without anyone asking.

One loop, no threads of its own: every ``poll`` seconds it drains the store's
inbox (recorders' "trial saved" notes), every ``scan_interval`` seconds it
rescans the whole store (the fallback that works on any network filesystem),
renews its claims, collects finished tasks and hands queued trials to Dask
while there are free worker slots. Tracking runs on the Dask workers
(labrig.service.task); the loop only claims, submits and records.

Bounded retries: a failed attempt is counted in ``DATA/.labrig/state`` with
its error and the trial is tried again after a back-off, at most ``retries``
times; then it is listed as ``failed: reason`` until someone clears it
(``labrig worker DATA --retry-failed``). A Dask worker that dies mid-task is
handled by Dask itself (the scheduler re-runs the task elsewhere); the claim
stays with this process, whose heartbeat shows it is alive.
"""
from __future__ import annotations

import dataclasses
import logging
import threading
import time
from pathlib import Path

from labrig.store.inbox import drain
from labrig.service.claims import ClaimBook
from labrig.service.scan import QUEUED, RUNNING, Classifier, latest_run
from labrig.service.state import AttemptRecords, subdir
from labrig.service.task import ClaimLostError, track_and_store

logger = logging.getLogger(__name__)


@dataclasses.dataclass
class Outcome:
    path: str
    outcome: str            # "tracked" | "failed" | "already" | "needs clicks"
    run: str = ""
    message: str = ""
    host: str = ""


@dataclasses.dataclass
class WorkerSettings:
    retries: int = 3                # attempts per trial
    lease: float = 60.0             # s without a heartbeat before a claim is presumed dead
    scan_interval: float = 30.0     # s between full scans of the store
    poll: float = 1.0               # s between inbox checks
    backoff: float = 30.0           # s before the first retry (doubles, at most 30 min)
    options: dict = dataclasses.field(default_factory=dict)   # tracker keyword arguments
    track_fn: object = None         # replaces the tracker (tests, benchmarks)
    init_pattern: str = "{stem}.init.csv"
    autostart: bool = True          # trials without an init file start from the automatic start


class LabWorker:
    """The loop of ``labrig worker``. ``executor``: ``submit(fn, *args, key=...) -> future`` and ``slots()``."""

    def __init__(self, data_dir: str | Path, executor, settings: WorkerSettings | None = None,
                 clock=time.monotonic, wall=time.time):
        self.root = Path(data_dir)
        if not self.root.is_dir():
            from labrig.errors import ConfigError
            raise ConfigError(f"lab store {self.root} does not exist or is not a directory")
        self.s = settings or WorkerSettings()
        self.ex = executor
        self.clock, self.wall = clock, wall
        self.book = ClaimBook(subdir(self.root, "claims"), lease=self.s.lease, clock=clock, wall=wall)
        self.records = AttemptRecords(self.root)
        self.classifier = Classifier(self.root, retries=self.s.retries, init_pattern=self.s.init_pattern,
                                     autostart=self.s.autostart)
        self.pending: dict[Path, float] = {}          # trial -> time first seen (wall)
        self.saved: dict[Path, float] = {}            # trial -> saved time from its inbox note
        self.inflight: dict[str, tuple] = {}          # key -> (future, path, claim)
        self.outcomes: list[Outcome] = []
        self._next_scan = 0.0
        self._busy_round = True
        self._watch: dict[Path, float] = {}           # others' claims: next look (monotonic)

    # ---- one round
    def step(self) -> None:
        now = self.clock()
        if now >= self._next_scan:
            self._scan()
            self._next_scan = now + self.s.scan_interval
        for path, saved in drain(self.root):
            self.saved[path] = saved
            self.pending.setdefault(path, self.wall())
        self._collect()
        for key in self.book.heartbeat():
            fut, path, _ = self.inflight.pop(key, (None, None, None))
            if fut is not None:
                fut.cancel()
        self._dispatch()

    def run(self, stop: threading.Event | None = None, until_idle: bool = False,
            timeout: float | None = None) -> list[Outcome]:
        """Loop until *stop* is set (or, with until_idle, nothing is left to do); returns the outcomes."""
        t0 = self.clock()
        logger.info("lab worker on %s: scan every %.0f s, inbox every %.1f s, %d attempts, lease %.0f s",
                    self.root, self.s.scan_interval, self.s.poll, self.s.retries, self.s.lease)
        try:
            while not (stop is not None and stop.is_set()):
                self.step()
                if until_idle and self.idle:
                    break
                if timeout is not None and self.clock() - t0 > timeout:
                    logger.warning("lab worker: stopping after %.0f s with work left", timeout)
                    break
                if stop is not None:
                    stop.wait(self.s.poll)
                else:
                    time.sleep(self.s.poll)
        finally:
            for key in list(self.inflight):
                fut = self.inflight.pop(key)[0]
                fut.cancel()
                self.book.release(key)
        return self.outcomes

    @property
    def idle(self) -> bool:
        return not self.inflight and not self._busy_round

    # ---- parts
    def _scan(self) -> None:
        for st in self.classifier.scan():
            if st.state in (QUEUED, RUNNING) and st.key not in self.inflight:
                self.pending.setdefault(st.path, self.wall())

    def _collect(self) -> None:
        for key, (fut, path, _claim) in list(self.inflight.items()):
            if not fut.done():
                continue
            del self.inflight[key]
            try:
                res = fut.result()
            except ClaimLostError as exc:
                logger.warning("%s: %s", path.name, exc)
                self.book.held.pop(key, None)
                continue
            except Exception as exc:  # noqa: BLE001 - any failure of a task is one failed attempt, stored
                self._failed(key, path, f"{type(exc).__name__}: {exc}")
                continue
            self.book.release(key)
            if res["outcome"] == "needs clicks":
                self.records.needs_clicks(key, res["paws"], res.get("suggestion", ""), self.wall())
                self.outcomes.append(Outcome(str(path), "needs clicks", "", res["paws"], res.get("host", "")))
                logger.warning("%s: needs clicks for %s (the sure paws are in %s)", path.name, res["paws"],
                               res.get("suggestion", "?"))
                continue
            self.records.clear(key)
            self.outcomes.append(Outcome(str(path), res["outcome"], res.get("run", ""), "", res.get("host", "")))
            logger.info("%s: stored %s (tracked on %s)", path.name, res.get("run"), res.get("host"))

    def _failed(self, key: str, path: Path, msg: str) -> None:
        attempts = int(self.records.get(key).get("attempts", 0)) + 1
        wait = min(1800.0, self.s.backoff * 2 ** (attempts - 1))
        self.records.failed(key, msg[:2000], self.wall(), self.wall() + wait, self.book.host)
        self.book.release(key)
        self.outcomes.append(Outcome(str(path), "failed", "", msg, self.book.host))
        if attempts < self.s.retries:
            logger.warning("%s: attempt %d/%d failed (%s); retry in %.0f s", path.name, attempts,
                           self.s.retries, msg, wait)
            self.pending.setdefault(path, self.wall())
        else:
            logger.error("%s: failed %d times, giving up: %s", path.name, attempts, msg)

    def _dispatch(self) -> None:
        busy = False
        slots = max(1, int(self.ex.slots()))
        now = self.clock()
        for path in list(self.pending):
            if len(self.inflight) >= slots:
                busy = True                           # the rest waits for a free slot (not reopened)
                break
            if self._watch.get(path, 0.0) > now:
                busy = True
                continue
            st = self.classifier.classify(path)
            if st.key in self.inflight:
                self.pending.pop(path, None)
                continue
            if st.state == RUNNING:
                if not self.book.stale(st.key):
                    busy = True                       # another live worker has it: look again soon
                    self._watch[path] = now + min(5.0, self.s.lease / 4)
                    continue
                st = self.classifier.classify(path, ignore_claim=True)
            self._watch.pop(path, None)
            if st.state != QUEUED:
                self.pending.pop(path, None)
                continue
            busy = True
            wait = float(self.records.get(st.key).get("next_try", 0.0)) - self.wall()
            if wait > 0:                              # backing off after a failure
                self._watch[path] = now + min(wait, 5.0)
                continue
            self._submit(st, path)
        self._busy_round = busy

    def _submit(self, st, path: Path) -> None:
        claim = self.book.claim(st.key, {"trial": str(path.relative_to(self.root))})
        if claim is None:
            return
        if latest_run(path):                      # finished by another worker just now
            self.book.release(st.key)
            self.pending.pop(path, None)
            return
        try:
            saved = self.saved.get(path) or path.stat().st_mtime
        except OSError:
            saved = 0.0
        timing = {"saved": float(saved), "queued": float(self.pending.get(path, self.wall())),
                  "claimed": self.wall(), "attempt": st.attempts + 1, "service_worker": self.book.worker_id}
        try:
            fut = self.ex.submit(track_and_store, str(path), str(st.init) if st.init else None, claim.ref, self.s.options,
                                 self.s.track_fn, timing, key=f"labrig-track-{st.key}-{claim.token[:8]}")
        except Exception:
            self.book.release(st.key)
            raise
        self.inflight[st.key] = (fut, path, claim)
        self.pending.pop(path, None)
        logger.info("%s: handed to the cluster (attempt %d)", path.name, st.attempts + 1)


def track_store_now(data_dir: str | Path, settings: WorkerSettings | None = None,
                    timeout: float | None = None) -> list[Outcome]:
    """Track what the store has queued in this process, then return (``labrig demo``, scripts)."""
    from labrig.service.executors import InlineExecutor
    return LabWorker(data_dir, InlineExecutor(), settings or WorkerSettings(poll=0.05)).run(
        until_idle=True, timeout=timeout)
