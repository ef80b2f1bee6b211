"""Sessions in GIMP (issues 8, 14): Segment again after an added and a removed stroke, against
the first run.

In the real GIMP 3 of the host-test root (``tests/hosts``; needs root, and takes
the root's run lock), in both modes: GIMP's own Python running the jobs
(in-process) and the venv's through the bridge. Each mode starts a fresh GIMP
and runs Segment twice on two images: the first time on an image, then after
adding one stroke (the session's ``Propagator.update``), once while the session
process still has to start (a user's first run in a GIMP session) and once with
it running. The peer is the core's own fresh fit on the same strokes, timed in
GIMP's Python beside it; ``agreement`` is the share of pixels whose region equals
that fresh fit's (the propagation tests' update tolerance is 0.95).

    sudo .venv/bin/python benchmarks/run.py hosts [--size 320x240] [--method deepprop]
        [--only core|gimp]

``--only core`` runs the same scene without GIMP (no root needed): the job
through ``run_job`` in this Python and through a kept ``python -m patina.hosts.server
--serve``, each with a session, against ``patina.segment``'s fresh fit.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import sys
from pathlib import Path

from _common import print_table

HOSTS = Path(__file__).resolve().parents[1] / "tests" / "hosts"
sys.path.insert(0, str(HOSTS))  # session_scene (the scene GIMP's side runs too) and root


def _scene(size: tuple[int, int]):
    """The GIMP benchmark's scene (``session_scene``) as arrays: the image, then the strokes
    of each run (first, one added, one erased)."""
    import numpy as np
    from session_scene import paint, sample_pixels, session_strokes

    strokes, edits = session_strokes(size)
    runs = [np.zeros((size[1], size[0], 4), np.float32)]
    for rectangle in strokes:
        paint(runs[0], rectangle)
    for rectangle in edits:
        runs.append(runs[-1].copy())
        paint(runs[-1], rectangle)
    return sample_pixels("lighthouse", size), runs


_COLUMNS = ["mode, session process", "edit", "run s", "run / first", "core fresh fit s",
            "agreement"]
_TARGET = "Target: run / first <= 0.40 after an edit, agreement >= 0.95."
#: A user's time in the dialog before OK, for the session process started as it opens.
DIALOG_SECONDS = 5.0


def core(size: tuple[int, int], method: str) -> None:
    """The session without GIMP: in this Python and through a kept bridge."""
    import time

    import numpy as np

    import patina
    from patina.hosts import Bridge, Request
    from patina.hosts.run import clear_sessions, from_array, run_job, to_array

    image, runs = _scene(size)

    def request(scribbles, document):
        return Request("segment", {"method": method, "seed": 3},
                       {"image": from_array(image), "scribbles": from_array(scribbles)},
                       document=document)

    bridge = Bridge(sys.executable, patina.__version__)
    # A plug-in starts its session process as its dialog opens (Bridge.start): the process
    # loads the methods while the user sets the parameters, here DIALOG_SECONDS.
    early = Bridge(sys.executable, patina.__version__)
    runners = {"in-process (run_job)": (run_job, ("new", "running")),
               "bridge (--serve, pipes)": (bridge.run, ("new", "running")),
               f"bridge started {DIALOG_SECONDS:g} s before, as a dialog opens":
                   (early.run, ("new",))}
    rows = []
    try:
        for mode, (run, labels) in runners.items():
            if run == early.run:
                early.start()
                time.sleep(DIALOG_SECONDS)
            for attempt, label in enumerate(labels):
                clear_sessions()
                document = f"{mode}-{attempt}"
                for edit, scribbles in zip(("first", "added", "removed"), runs, strict=True):
                    start = time.perf_counter()
                    result = run(request(scribbles, document))
                    seconds = time.perf_counter() - start
                    if edit == "first":
                        first = seconds
                    start = time.perf_counter()
                    fresh = patina.segment(image, scribbles, method=method, seed=3)
                    fresh_seconds = time.perf_counter() - start
                    regions = to_array(result.layers[0][1])[:, :, :3]
                    got = np.argmin(np.abs(regions[:, :, None] - fresh.colors[None, None])
                                    .sum(3), 2)
                    rows.append((f"{mode}, {label} process", edit, seconds, seconds / first,
                                 fresh_seconds, float(np.mean(got == fresh.labels))))
    finally:
        bridge.close()
        early.close()
    print_table(f"Without GIMP: Segment ({method}, {size[0]} x {size[1]}, 20 strokes), then "
                "again after one added and after one erased stroke", _COLUMNS, rows,
                note="'new': the first job of this process (in-process: this Python already "
                "ran jobs after the first rows); core fresh fit: patina.segment on the same "
                f"strokes. {_TARGET}")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="bench hosts")
    parser.add_argument("--size", default="320x240", help="image size WxH")
    parser.add_argument("--method", default="deepprop", choices=["deepprop", "ip"])
    parser.add_argument("--only", choices=["core", "gimp"])
    args, _ = parser.parse_known_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    if args.only != "gimp":
        core(size, args.method)
    if args.only == "core":
        return
    from root import PATINA, Root, build, cache_dir

    rows = []
    with open(cache_dir() / ".run-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one user of the root's checkout at a time
        with Root(build()) as root:
            root.install_patina()
            try:
                for mode in ("in-process", "bridge"):
                    root.set_in_process(mode == "in-process")
                    out = f"/tmp/patina-bench-session-{mode}.json"
                    root.host_path(out).unlink(missing_ok=True)
                    code = (f"import sys; sys.path.insert(0, '{PATINA}/tests/hosts'); "
                            f"import gimp_cases; gimp_cases.bench_session('{out}', '{mode}', "
                            f"{size!r}, '{args.method}')")
                    run = root.gimp_batch(code, timeout=1800)
                    path = root.host_path(out)
                    if not path.exists():
                        raise RuntimeError(f"no report from GIMP:\n{run.stderr[-4000:]}")
                    for case in json.loads(path.read_text())["cases"]:
                        if [r["status"] for r in case["runs"]] != ["success"] * 3:
                            raise RuntimeError(f"{mode}: {case}")
                        first = case["runs"][0]["seconds"]
                        rows += [(f"{mode}, {case['name']}", r["edit"], r["seconds"],
                                  r["seconds"] / first, r["fresh_seconds"], r["agreement"])
                                 for r in case["runs"]]
            finally:
                root.set_in_process(True)
    print_table(f"GIMP: Segment ({args.method}, {size[0]} x {size[1]}, 20 strokes), then again "
                "after one added and after one erased stroke", _COLUMNS, rows,
                note="runs: the plug-in call as a script makes it (PDB), in GIMP; core fresh "
                f"fit: patina.segment on the same strokes in GIMP's Python. {_TARGET}")
