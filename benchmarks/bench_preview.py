"""The dialogs' previews (issue 22 point 3): how soon a changed control shows, at 1 MP.

Same run, side by side, for each job with a preview: its first preview on an image
(which pays the session's preparation), then a preview after each of five changes of a
control (the target: at most 0.15 s), and the peer, what a user does without a preview:
the job run again at full size after the same change. Both in this Python (``run_job``,
what GIMP's and Krita's own Python do when they import the core) and through a kept
``python -m patina.hosts.server --serve`` (the bridge: an install whose host Python has no
core), at the GIMP dialog's pane size.

- Water Stains (a reduced preview): the water amount changes; the bundled cement-block
  photo at 1155 x 866 with a source line across its top.
- Weather (through its session): the amount changes; the bundled gear photo at 1155 x 866,
  a region and the two weathering points.
- Reflection Composite (through its session): an object moves; the synthetic lake of the
  reflection tests at 1155 x 866, its matte made once beforehand, a 40 x 300 pole.

    make bench BENCH_ARGS="preview"
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from _common import print_table

import patina
from patina.hosts import Bridge, Request, run_job
from patina.hosts.methods.reflection import MATTE
from patina.hosts.run import clear_sessions, from_array
from patina.samples import load_sample

SIZE = (1155, 866)  # 1.0 MP
PANE = 256  # the GIMP dialog's preview pane (plug-in: PREVIEW_SIDE)
CHANGES = 5
TARGET = 0.15

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def _photo(name: str):
    """A bundled photo at 1 MP as an 8-bit raster, as the hosts send an 8-bit image."""
    return from_array(cv2.resize(load_sample(name)[..., :3], SIZE,
                                 interpolation=cv2.INTER_AREA), "|u1")


def _stains() -> tuple[Request, list]:
    request = Request("water_stains", {"water_amount": 600.0},
                      {"image": _photo("cement_blocks")},
                      {"source": [[[40.0, 30.0], [1110.0, 44.0]]]}, document="bench-stains")

    def change(i: int) -> None:
        request.params["water_amount"] = 600.0 + 100.0 * (i + 1)

    return request, change


def _weather() -> tuple[Request, list]:
    region = np.zeros(SIZE[::-1], np.float32)
    region[60:800, 150:1000] = 1
    request = Request("weather", {"amount": 0.5},
                      {"image": _photo("wool_mill_machine"),
                       "region": from_array(region)},
                      values={"weathering": [[300.0, 300.0], [600.0, 450.0]]},
                      document="bench-weather")

    def change(i: int) -> None:
        request.params["amount"] = 0.5 + 0.08 * (i + 1)

    return request, change


def _composite() -> tuple[Request, list]:
    from reflection_scenes import make_scene
    from test_hosts_roles import FakeHost

    from patina.hosts import collect

    scene = make_scene(height=SIZE[1], width=SIZE[0], seed=31)
    host = FakeHost(scene.image, layers={"scribbles": scene.strokes},
                    region=scene.region.astype(np.float32))
    matte = run_job(collect("reflection_matte", host, {"flat": True}))
    pole = np.zeros((300, 40, 4), np.float32)
    pole[:, :, :3], pole[:, :, 3] = (0.9, 0.1, 0.1), 1.0
    files = {MATTE: matte.files[MATTE]}

    def request_at(x: int) -> Request:
        placed = FakeHost(scene.image, placed=[("object pole", pole, (x, 260))], files=files)
        made = collect("reflection_composite", placed, {})
        made.document = "bench-composite"
        return made

    request = request_at(400)

    def change(i: int) -> None:
        moved = request_at(400 + 60 * (i + 1))
        request.rasters, request.values = moved.rasters, moved.values

    return request, change


def _timed(run, request: Request) -> float:
    start = time.perf_counter()
    run(request)
    return time.perf_counter() - start


def main(argv: list[str]) -> None:
    bridge = Bridge(sys.executable, patina.__version__)
    rows = []
    try:
        for label, scene in (("Water Stains (reduced)", _stains),
                             ("Weather (session)", _weather),
                             ("Reflection Composite (session)", _composite)):
            for mode, run in (("in-process", run_job), ("bridge", bridge.run)):
                clear_sessions()
                request, change = scene()
                request.preview = PANE
                first = _timed(run, request)
                previews, fulls = [], []
                for i in range(CHANGES):
                    change(i)
                    request.preview = PANE
                    previews.append(_timed(run, request))
                    request.preview = 0  # the peer: the job again at full size
                    fulls.append(_timed(run, request))
                after = statistics.median(previews)
                rows.append((label, mode, first, after, max(previews),
                             statistics.median(fulls), statistics.median(fulls) / after,
                             "yes" if max(previews) <= TARGET else "no"))
    finally:
        bridge.close()
    print_table(f"Previews at {SIZE[0]} x {SIZE[1]} (1 MP), a {PANE}-px pane: after a change, "
                "against the job run again at full size", (
                    "job", "mode", "first preview s", "preview after a change s (median)",
                    "max s", "full run after the change s (median)", "full / preview",
                    f"max <= {TARGET} s"), rows,
                note=f"{CHANGES} changes each; the first preview prepares the session (the "
                "weathering's decomposition, the matte's rays) or loads the kernels")
