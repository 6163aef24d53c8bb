"""What the TUI's live preview costs while a trial is recorded, and whether it takes capture time.

The real app (LabrigApp, headless, 120x40) runs on the sim rig (frames
pre-rendered, so rendering does not count; the triggerbox emulator in real
time). A trial is recorded through labrig.acquire.service.record in a thread
while the UI shows either the Rig screen (four previews, drawn through the
rig's PreviewThrottle) or the Track screen (no preview drawn: the baseline,
same run). Reported: the UI thread's CPU share of one core during the trial,
frames lost, capture wall time; and the UI thread's share in the idle live
view between trials, throttled vs drawing at every 0.5 s tick (share 1.0).
"""
from __future__ import annotations

import asyncio
import os
import tempfile
import threading
import time
from pathlib import Path

from labrig.acquire import service as acquisition
from labrig.acquire.rig import open_rig
from labrig.config import default_config
from labrig.sim.backend import scene_for_config
from labrig.store.trial import TrialMeta

PRERENDER = 8


def _config(data: Path, width: int, height: int):
    cfg = default_config().model_copy(update={"data_dir": data})
    for c in cfg.cameras:
        c.roi.width, c.roi.height = width, height
    return cfg


async def _session(cfg, screen: str, n: int, idle_s: float, share: float | None) -> dict:
    from labrig.tui.app import LabrigApp
    app = LabrigApp(cfg, rig_factory=lambda c: open_rig(c, sim_source=scene_for_config(c, scene_frames=PRERENDER),
                                                        prerender=PRERENDER),
                    live_preview=True, log_path=Path(cfg.data_dir) / "tui.log")
    out: dict = {}
    async with app.run_test(size=(120, 40)) as pilot:
        t0 = time.monotonic()
        while app.rig is None or not all(app.rig.preview.version):
            if time.monotonic() - t0 > 120:
                raise RuntimeError("the rig did not open / preview did not start")
            await pilot.pause(0.1)
        saved = acquisition.RECORDING_SHARE, acquisition.IDLE_SHARE
        if share is not None:                 # the unthrottled comparison: the budget lifted
            app.rig.throttle.set_share(share)
            acquisition.RECORDING_SHARE = acquisition.IDLE_SHARE = share
        if screen != "rig":
            await pilot.press("4")
        # idle live view
        cpu0, wall0 = time.thread_time(), time.monotonic()
        await pilot.pause(idle_s)
        out["idle_share"] = (time.thread_time() - cpu0) / (time.monotonic() - wall0)
        # a trial, recorded in a thread like the Record screen's worker does
        result: dict = {}
        meta = TrialMeta("bench", "bench", f"{screen}-{share}", cfg.rig_name)

        def record() -> None:
            try:
                result["report"] = acquisition.record(app.rig, meta, n, None, cancel=threading.Event())
            except Exception as exc:      # noqa: BLE001 - reported below
                result["error"] = exc
        th = threading.Thread(target=record)
        cpu0, wall0 = time.thread_time(), time.monotonic()
        th.start()
        while th.is_alive():
            await pilot.pause(0.1)
        out["rec_share"] = (time.thread_time() - cpu0) / (time.monotonic() - wall0)
        if "error" in result:
            raise result["error"]
        rep = result["report"]
        out["lost"] = sum(c.expected - c.received for c in rep.cameras)
        out["capture_s"] = rep.capture_s
        out["draws"] = app.rig.throttle.updates
        rep.path.unlink(missing_ok=True)
        acquisition.RECORDING_SHARE, acquisition.IDLE_SHARE = saved
    return out


def run(quick: bool) -> list[dict]:
    n, idle = (250, 4.0) if quick else (500, 10.0)
    width, height = (512, 176) if quick else (2048, 700)       # full: the real sensor
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("LABRIG_BENCH_DIR", "."), prefix=".bench-prev-") as d:
        cfg = _config(Path(d) / "data", width, height)
        base = asyncio.run(_session(cfg, "track", n, idle, None))
        prev = asyncio.run(_session(cfg, "rig", n, idle, None))
        free = asyncio.run(_session(cfg, "rig", n, idle, 1.0))
    what = f"4 cameras {width}x{height}, {n} frames at 250 Hz"
    rows.append(dict(benchmark="preview: UI thread CPU during a trial (Rig screen, throttled)",
                     value=round(100 * prev["rec_share"], 1), unit="% of a core",
                     baseline=round(100 * base["rec_share"], 1),
                     note=f"baseline: Track screen, no preview drawn; {what}; budget 3% while recording"))
    rows.append(dict(benchmark="preview: frames lost during the trial", value=prev["lost"], unit="frames",
                     baseline=base["lost"], note="baseline: no preview drawn"))
    rows.append(dict(benchmark="preview: capture wall time", value=round(prev["capture_s"], 2), unit="s",
                     baseline=round(base["capture_s"], 2), note=f"{n / 250:.1f} s of pulses; baseline: no preview"))
    rows.append(dict(benchmark="preview: UI thread CPU, idle live view (throttled)",
                     value=round(100 * prev["idle_share"], 1), unit="% of a core",
                     baseline=round(100 * free["idle_share"], 1),
                     note="baseline: unthrottled (drawn at every 0.5 s tick); budget 10% between trials"))
    rows.append(dict(benchmark="preview: UI thread CPU during a trial, unthrottled",
                     value=round(100 * free["rec_share"], 1), unit="% of a core",
                     baseline=round(100 * prev["rec_share"], 1), note="baseline: throttled"))
    return rows
