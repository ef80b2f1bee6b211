"""Weathering with geometric details (thesis chapter 4): preprocessing, edits, detail energy.

Peers from the same run: Bandeira and Walter's method (``geometric_details=False``)
for every time and for the Laplacian-energy figure, and the thesis's Table 4.1
times (C++ on a 2.8 GHz Core i7, 2011).

    benchmarks/run.py weathering [--repeat N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from _common import print_table, timeit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

# Table 4.1: (figure, target (width, height), exemplar (width, height) or None, seconds).
TABLE_4_1 = [
    ("Fig. 4.1", (260, 320), None, 4.26),
    ("Fig. 4.7", (280, 348), None, 3.32),
    ("Fig. 4.9 transfer", (541, 291), (174, 189), 2.41),
    ("Fig. 4.10 top", (265, 333), None, 4.31),
    ("Fig. 4.10 bottom", (409, 318), None, 5.39),
    ("Fig. 4.11", (637, 421), None, 7.77),
    ("Fig. 4.12 transfer", (304, 625), (131, 147), 1.67),
    ("640 x 480 (issue target 0.5 s)", (640, 480), None, float("nan")),
]
ENERGY_AMOUNT = 0.6
GEAR_LEAST, GEAR_MOST = (43, 247), (78, 238)   # in the 720 x 480 rusty-machinery photo


def _scene(size: tuple[int, int]):
    """The rusty-machinery photo resized to ``size`` (w, h), a full-frame region, scaled samples."""
    from patina.samples import load_sample

    photo = load_sample("wool_mill_machine")
    width, height = size
    image = np.clip(cv2.resize(photo, (width, height), interpolation=cv2.INTER_AREA), 0, 1)
    sx, sy = width / photo.shape[1], height / photo.shape[0]
    roi = np.zeros((height, width), np.float32)
    roi[4:-4, 4:-4] = 1
    least = (round(GEAR_LEAST[0] * sx), round(GEAR_LEAST[1] * sy))
    most = (round(GEAR_MOST[0] * sx), round(GEAR_MOST[1] * sy))
    return image, roi, least, most


def _session(size, exemplar_size, details: bool):
    from patina.weathering import WeatheringSession

    image, roi, least, most = _scene(size)
    if exemplar_size is None:
        return lambda: WeatheringSession(image, roi, least, most, geometric_details=details)
    exemplar, ex_roi, ex_least, ex_most = _scene(exemplar_size)
    return lambda: WeatheringSession.transfer(image, roi, exemplar, ex_roi, ex_least, ex_most,
                                              geometric_details=details)


def bench_preprocessing(repeat: int) -> None:
    rows = []
    for title, size, exemplar, thesis in TABLE_4_1:
        ours, detailed = timeit(_session(size, exemplar, True), repeat=repeat)
        ours_cpu = _cpu(_session(size, exemplar, True), repeat)
        base, baseline = timeit(_session(size, exemplar, False), repeat=repeat)
        label = f"{size[0]}x{size[1]}" + (f" + {exemplar[0]}x{exemplar[1]}" if exemplar else "")
        # The Laplacian-energy figure of issue point 7 at this size (amount 0.6).
        image = detailed.set_amount(ENERGY_AMOUNT)
        new = detailed.result().details == 1
        ratio = _energy(image, new) / _energy(baseline.set_amount(ENERGY_AMOUNT), new) \
            if new.any() else float("nan")
        rows.append([title, label, ours, ours_cpu, base, thesis, ours / thesis
                     if thesis == thesis else float("nan"), f"{new.mean():.1%}", ratio])
    print_table("Preprocessing (degree and appearance maps, Eq. 4.2 decomposition, Eq. 4.3 "
                f"synthesis), seconds, best of {repeat}",
                ["image", "size", "with details", "with details, CPU time", "Bandeira-Walter",
                 "thesis Table 4.1",
                 "ours / thesis", "pixels gaining details", "Laplacian energy / B-W"], rows,
                note="Rusty-machinery photo resized to each size (transfer rows: its resized "
                "copy as exemplar); region = whole frame less 4 px; energy ratio after "
                f"weathering by {ENERGY_AMOUNT:g}, over the pixels that gained details.")


def bench_edits(repeat: int) -> None:
    from patina.weathering import WeatheringSession

    image, roi, least, most = _scene((1200, 834))           # 1.0 Mpx
    rows = []
    for details in (True, False):
        label = "with details" if details else "Bandeira-Walter"
        session = WeatheringSession(image, roi, least, most, geometric_details=details)
        session.set_amount(0.3)
        dab, _ = timeit(lambda s=session: s.dab(600, 417, radius=100, speed=0.2), repeat=repeat)
        # "Real time using a rather large brush with radius 400 pixels" (§4.5).
        large, _ = timeit(lambda s=session: s.dab(600, 417, radius=400, speed=0.2),
                          repeat=repeat)
        amount, _ = timeit(lambda s=session: s.set_amount(0.55), repeat=repeat)
        amount_cpu = _cpu(lambda s=session: s.set_amount(0.55), repeat)
        session.set_amount(0.0, mode="deweather")            # builds the M' synthesis once
        dewe, _ = timeit(lambda s=session: s.set_amount(0.55, mode="deweather"), repeat=repeat)
        rows.append([label, 1000 * dab, 1000 * large, 1000 * amount, 1000 * amount_cpu,
                     1000 * dewe])
    print_table(f"Edits on a 1200 x 834 (1.0 Mpx) region, ms, best of {repeat}",
                ["method", "brush dab r=100 (target 20)", "dab r=400", "new amount (target 100)",
                 "new amount, CPU time", "new deweather amount"], rows, ratio_of=3,
                baseline_row=1, note="Wall times, and the CPU time of the process (which "
                "a loaded machine does not inflate); ratios of the new-amount wall time.")


def _cpu(fn, repeat: int) -> float:
    """Mean process CPU time of ``fn`` in seconds."""
    start = time.process_time()
    for _ in range(repeat):
        fn()
    return (time.process_time() - start) / repeat


def _energy(image: np.ndarray, mask: np.ndarray) -> float:
    from scipy import ndimage

    from patina.image import luminance

    return float(np.mean(ndimage.laplace(luminance(image).astype(np.float64))[mask] ** 2))


def bench_energy() -> None:
    from test_weathering import LEAST, MOST, rusty_plate

    import patina

    plate = rusty_plate()
    plate_roi = np.zeros(plate.shape[:2], np.float32)
    plate_roi[4:-4, 4:-4] = 1
    photo, photo_roi, photo_least, photo_most = _scene((720, 480))
    yy, xx = np.mgrid[:480, :720]
    gear = (((xx - 85) ** 2 + (yy - 270) ** 2) <= 72**2).astype(np.float32)
    scenes = [("synthetic rusty plate", plate, plate_roi, LEAST, MOST, 1.0),
              ("rusty machinery, gear", photo, gear, photo_least, photo_most, 0.85),
              ("rusty machinery, whole frame", photo, photo_roi, photo_least, photo_most, 0.85)]
    rows = []
    for title, image, roi, least, most, amount in scenes:
        ours = patina.weather(image, roi, least, most, amount=amount)
        base = patina.weather(image, roi, least, most, amount=amount, geometric_details=False)
        new = ours.details == 1
        dew = patina.deweather(image, roi, least, most, amount=amount)
        dew_base = patina.deweather(image, roi, least, most, amount=amount,
                                    geometric_details=False)
        smoothed = dew.details == -1
        rows.append([title, f"{new.mean():.1%}", _energy(ours.image, new),
                     _energy(base.image, new), _energy(ours.image, new) / _energy(base.image, new),
                     _energy(dew.image, smoothed) / _energy(dew_base.image, smoothed)])
    print_table("Laplacian energy of the luminance where weathering added details (Eq. 4.4)",
                ["scene", "pixels gaining details", "with details", "Bandeira-Walter",
                 "ratio (issue: >= 1.5)", "deweathered ratio (Eq. 4.5, < 1)"], rows,
                note="Mean squared Laplacian over the pixels whose degree rose by >= t (for "
                "deweathering: fell by >= t); amount 1.0 (plate) and 0.85 (photo).")


def bench_host_session(repeat: int) -> None:
    """Issue point 9: the weathering_brush job again on the same image uses its session."""
    import patina
    from patina.hosts import Request
    from patina.hosts.run import clear_sessions, from_array, run_job

    image, roi, least, most = _scene((640, 480))
    brush = np.zeros((480, 640), np.float32)
    brush[100:300, 150:450] = 1
    request = Request("weathering_brush", {"amount": 0.8},
                      {"image": from_array(image), "region": from_array(roi),
                       "brush": from_array(np.dstack([brush] * 4))},
                      values={"weathering": [list(least), list(most)]}, document="bench")
    rows = []
    for details in (True, False):
        request.params["geometric_details"] = details
        colds, warms = [], []
        for _ in range(repeat):
            clear_sessions()
            start = time.perf_counter()
            run_job(request)
            colds.append(time.perf_counter() - start)
            start = time.perf_counter()
            run_job(request)
            warms.append(time.perf_counter() - start)
        core, _ = timeit(lambda d=details: patina.weather(image, roi, least, most, amount=0.8,
                                                          brush=brush, geometric_details=d),
                         repeat=repeat)
        rows.append(["with details" if details else "Bandeira-Walter", min(colds), min(warms),
                     f"{min(warms) / min(colds):.2f}x", core])
    clear_sessions()
    print_table(f"Host job weathering_brush on 640 x 480, seconds, best of {repeat}",
                ["method", "first run", "second run (session)", "second / first",
                 "patina.weather (core)"], rows,
                note="run_job in this Python with a document (the host contract's sessions): "
                "the second run keeps the decomposition and synthesis.")


def bench_two_materials(out: Path) -> None:
    """Issue 21: one clean material with one weathered spot, with and without details."""
    import weathering_scenes as ws

    rows, sheet = [], []
    for scene in ws.scenes():
        f = ws.figures(scene)
        rows.append([scene.title, "tuned" if scene.tuned else "held out",
                     "yes" if f["two materials"] else "no (B-W degrees)", f["growth"],
                     f["connected"], f["colours in rust"], f["relief / patch"],
                     f["no-details relief / patch"], f["relief / no-details"], f["halo"],
                     f["own share"], f["grown share"], f["halo over own"], f["halo no-details"],
                     f["halo dew"], f["steps"], f["steps no-details"], f["photo steps"],
                     f["clean degree p99"], f["dew dE"], f["dew texture"], f["dew far change"]])
        sheet.append((f"{scene.title} ({scene.licence})",
                      [scene.image, f["ours"].image, f["base"].image, f["dew"].image]))
    print_table("Two-material surfaces (issue 21): weather 0.6 and deweather 1.0, with and "
                "without (--no-details) geometric details from the same run",
                ["scene", "tuning", "two materials", "growth (new / patch)",
                 "new connected to spot", "colours in weathered p1-p99", "relief / patch",
                 "no-details relief / patch", "relief / no-details (>= 1.5)", "halo px",
                 "patch's own share beyond", "grown share beyond",
                 "halo px over the patch's share", "halo px no-details",
                 "halo px deweathered", "far p99 step", "far p99 step no-details",
                 "photo's p99 step", "clean degree p99", "deweathered dE to clean",
                 "deweathered relief / clean's",
                 "deweathered p99 |dL*| far from the patch"], rows,
                note="New = clean pixels (truth < 0.02, or degree < 0.5 without truth) turned "
                "from degree < 0.5 to >= 0.9; relief = std of L* less its 2-px Gaussian; halo = "
                "pixels pushed beyond both materials' 5th/95th L* by > 5 (the patch's own share "
                "of its pixels beyond them, the grown pixels' share, and the halo less the "
                "patch's share of the grown pixels: those whose degree rose to 0.5 or more); "
                "steps over clean pixels > 24 px from the weathered area (nan: none that far); "
                "deweathered far: the p99 change of L* over clean pixels > 24 px from the "
                "weathered spot. --no-details is Bandeira and Walter's rendering (reflectance "
                "only) on this method's degrees where two materials are told; on the issue's "
                "scenes their degrees too (main) grow nothing to 0.9 and leave 303 and 200 halo "
                "pixels. The thesis gives no figures for these.")
    path = out / "weathering_two_materials.png"
    ws.contact_sheet(sheet, path)
    print(f"contact sheet: {path}")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="bench_weathering")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="folder for the two-material contact sheet")
    parser.add_argument("--only", choices=("two-materials",), default=None)
    args, _ = parser.parse_known_args(argv)
    bench_two_materials(args.out)
    if args.only:
        return
    bench_preprocessing(args.repeat)
    bench_edits(max(args.repeat, 5))
    bench_energy()
    bench_host_session(args.repeat)
