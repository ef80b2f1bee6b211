"""Edit propagation (issue 3): segmentation quality, colorization quality and speed.

    make bench BENCH_ARGS="propagation --data ../shared/data"
    python benchmarks/run.py propagation --data ../shared/data [--only quality|colorization|speed]
        [--limit N]

- quality: the 50 GrabCut images with ``scribbles_set1``; macro precision,
  recall and F1 of the foreground at probability 0.5, the 128 band ignored;
  DeepProp (default, i.e. with the GrabCut refinement, and the thesis's
  pipeline alone), its update after one added stroke against a fresh fit,
  Instant Propagation, ``skimage.segmentation.random_walker`` and
  ``cv2.grabCut`` initialised from the scribbles, all in one run.
- colorization: the ``glasses`` and ``flag`` pairs against their colour
  originals (PSNR, mean CIEDE2000): DeepProp, IP and Levin et al. 2004.
- speed: 620 x 413 with about 7,700 stroke pixels in 20 strokes against
  random_walker on the same strokes; an update after one added stroke;
  1800 x 1200 with about 18,000 stroke pixels, with its peak memory.
"""

from __future__ import annotations

import argparse
import glob
import multiprocessing
import resource
import time
from pathlib import Path

import cv2
import numpy as np
from _common import print_table

from patina.image import load
from patina.inputs import Scribbles, read_scribbles
from patina.propagation import Propagator, colorize

_COLORS = np.array([[1, 0, 0], [0, 0, 1]], np.float32)


def _f1(fg: np.ndarray, trimap: np.ndarray) -> tuple[float, float, float]:
    valid = trimap != 128
    truth = trimap == 255
    tp = np.sum(fg & truth & valid)
    precision = tp / max(np.sum(fg & valid), 1)
    recall = tp / max(np.sum(truth & valid), 1)
    return precision, recall, 2 * precision * recall / max(precision + recall, 1e-12)


def _grabcut_items(data: Path, limit: int | None):
    from PIL import Image

    root = data / "grabcut"
    names = sorted(Path(p).name[: -len("-anno.png")]
                   for p in glob.glob(str(root / "scribbles_set1" / "*-anno.png")))
    for name in names[:limit]:
        stem = "124080" if name == "124084" else name  # the one name that differs (README)
        image = load(glob.glob(str(root / "images" / f"{stem}.*"))[0])[:, :, :3]
        anno = np.asarray(Image.open(root / "scribbles_set1" / f"{name}-anno.png"))
        trimap = np.asarray(Image.open(root / "gt_trimap" / f"{stem}.png"))
        trimap = trimap[:, :, 0] if trimap.ndim == 3 else trimap
        labels = np.full(anno.shape, -1, np.int32)
        labels[anno == 1] = 0
        labels[anno == 2] = 1
        yield name, image, labels, trimap


def _without_last_stroke(labels: np.ndarray) -> np.ndarray:
    """The scribbles minus the background's last connected stroke (in raster order)."""
    count, components = cv2.connectedComponents((labels == 1).astype(np.uint8), connectivity=8)
    fewer = labels.copy()
    if count > 2:
        fewer[components == count - 1] = -1
    return fewer


def _timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start


def quality(data: Path, limit: int | None) -> None:
    from skimage.segmentation import random_walker

    methods = ["DeepProp (default: + GrabCut refinement)", "DeepProp, thesis pipeline only",
               "DeepProp update (+1 stroke)", "IP (Li et al. 2010)", "random_walker",
               "cv2.grabCut"]
    scores = {m: [] for m in methods}
    times = {m: [] for m in methods}
    learn_fresh, learn_update = [], []
    for name, image, labels, trimap in _grabcut_items(data, limit):
        strokes = Scribbles(labels, _COLORS)

        prop = Propagator(image)
        _, t_fit = _timed(prop.fit, strokes)
        seg, t_pred = _timed(prop.predict)
        scores[methods[0]].append(_f1(seg.probabilities[:, :, 0] >= 0.5, trimap))
        times[methods[0]].append(t_fit + t_pred)
        prop.refine = False
        raw, t_raw = _timed(prop.predict)
        scores[methods[1]].append(_f1(raw.probabilities[:, :, 0] >= 0.5, trimap))
        times[methods[1]].append(t_fit + t_raw)
        # Update: fit without one stroke, then add it; compare with the fresh fit above.
        partial = Propagator(image).fit(Scribbles(_without_last_stroke(labels), _COLORS))
        partial.predict()
        _, t_up = _timed(partial.update, strokes)
        up, t_up_pred = _timed(partial.predict)
        scores[methods[2]].append(_f1(up.probabilities[:, :, 0] >= 0.5, trimap))
        times[methods[2]].append(t_up + t_up_pred)
        learn_fresh.append(t_fit)
        learn_update.append(t_up)
        ip_prop = Propagator(image, method="ip", refine=False)
        _, t_ip_fit = _timed(ip_prop.fit, strokes)
        ip, t_ip = _timed(ip_prop.predict)
        t_ip += t_ip_fit
        scores[methods[3]].append(_f1(ip.probabilities[:, :, 0] >= 0.5, trimap))
        times[methods[3]].append(t_ip)
        rw, t_rw = _timed(random_walker, image, labels + 1, channel_axis=-1)
        scores[methods[4]].append(_f1(rw == 1, trimap))
        times[methods[4]].append(t_rw)
        mask = np.full(labels.shape, cv2.GC_PR_BGD, np.uint8)
        mask[labels == 0] = cv2.GC_FGD
        mask[labels == 1] = cv2.GC_BGD
        bgr = np.ascontiguousarray(np.round(image[:, :, ::-1] * 255).astype(np.uint8))
        _, t_gc = _timed(cv2.grabCut, bgr, mask, None, np.zeros((1, 65)), np.zeros((1, 65)), 5,
                         cv2.GC_INIT_WITH_MASK)
        scores[methods[5]].append(_f1((mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD), trimap))
        times[methods[5]].append(t_gc)
        print(f"  {name}: " + ", ".join(f"{m.split(' (')[0][:22]} {scores[m][-1][2]:.3f}"
                                         for m in methods), flush=True)
    rows = []
    for m in methods:
        p, r, f = np.mean(scores[m], axis=0)
        sd = np.std([s[2] for s in scores[m]])
        rows.append([m, p, r, f, sd, float(np.mean(times[m]))])
    print_table(f"Foreground segmentation, GrabCut dataset, scribbles_set1, {len(learn_fresh)} "
                "images (macro averages, threshold 0.5, 128 band ignored)",
                ["method", "precision", "recall", "F1", "F1 sd", "s / image"], rows,
                ratio_of=5, note="update: fitted without the last background stroke, then "
                "update() with it; learning-only time fresh "
                f"{np.mean(learn_fresh):.3f} s, update {np.mean(learn_update):.3f} s "
                f"({np.mean(learn_update) / np.mean(learn_fresh):.2f}x)")


def colorization(data: Path) -> None:
    from skimage.color import deltaE_ciede2000, rgb2lab

    rows = []
    for name in ("glasses", "flag"):
        root = data / "colorization"
        gray = load(root / f"{name}_gray.png")
        truth = load(root / f"{name}_color_gt.jpg")[:, :, :3]
        strokes = read_scribbles(marked=load(root / f"{name}_marked.png"), like=gray)
        for method in ("deepprop", "ip", "levin"):
            out, seconds = _timed(colorize, gray, strokes, method=method)
            mse = float(np.mean((out - truth) ** 2))
            delta = float(np.mean(deltaE_ciede2000(rgb2lab(out), rgb2lab(truth))))
            rows.append([f"{name}: {method}", 10 * np.log10(1.0 / mse), delta, seconds])
    print_table("Colorization against the colour originals (Levin et al. 2004 = 'levin')",
                ["image: method", "PSNR dB", "mean dE2000", "seconds"], rows)


def _scene(height: int, width: int, stroke_width: int, length_fraction: float,
           labels: int = 2, strokes: int = 20, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """scikit-image's coffee at the given size with ``strokes`` random straight strokes."""
    from skimage import data, transform

    image = transform.resize(data.coffee(), (height, width), anti_aliasing=True).astype(
        np.float32)
    rng = np.random.default_rng(seed)
    out = np.full((height, width), -1, np.int32)
    length = int(width * length_fraction)
    for i in range(strokes + 1):  # the last one is the stroke an update adds
        canvas = np.zeros((height, width), np.uint8)
        x0 = int(rng.integers(width // 10, width - width // 10 - length))
        y0 = int(rng.integers(height // 10, height - height // 10))
        angle = rng.uniform(0, np.pi)
        x1, y1 = int(x0 + length * np.cos(angle)), int(y0 + length * np.sin(angle))
        cv2.line(canvas, (x0, y0), (x1, y1), 1, stroke_width)
        out[(canvas > 0) & (out < 0)] = i % labels if i < strokes else strokes + 10
    return image, out


def _big_case(queue) -> None:
    image, labels = _scene(1200, 1800, 4, 0.10)
    labels[labels > 10] = -1
    strokes = Scribbles.from_labels(labels)
    start = time.perf_counter()
    prop = Propagator(image, refine=False).fit(strokes)
    prop.predict()
    thesis = time.perf_counter() - start
    prop.refine = True
    start = time.perf_counter()
    prop.predict()
    refine = time.perf_counter() - start
    queue.put((int(np.sum(labels >= 0)), thesis, thesis + refine,
               resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))


def speed() -> None:
    from skimage.segmentation import random_walker

    image, all_labels = _scene(413, 620, 4, 0.12)
    labels = np.where(all_labels > 10, -1, all_labels)
    added = np.where(all_labels > 10, 0, all_labels)
    strokes, more = Scribbles(labels, _COLORS), Scribbles(added, _COLORS)
    _, t_rw = _timed(random_walker, image, labels + 1, channel_axis=-1)
    prop = Propagator(image, refine=False)
    _, t_fit = _timed(prop.fit, strokes)
    _, t_pred = _timed(prop.predict)
    prop.refine = True
    _, t_refine = _timed(prop.predict)
    prop.refine = False
    _, t_up = _timed(prop.update, more)
    _, t_up_pred = _timed(prop.predict)
    rows = [["random_walker", t_rw],
            ["DeepProp: learn + estimate + post-process", t_fit + t_pred],
            ["  of which learning (Algorithm 2)", t_fit],
            ["DeepProp + GrabCut refinement (default segment)", t_fit + t_refine],
            ["DeepProp update after one added stroke (+ estimate, post-process)",
             t_up + t_up_pred]]
    print_table(f"Speed, 620 x 413, {np.sum(labels >= 0)} stroke pixels in 20 strokes, 2 labels "
                "(thesis Fig. 6.1: 97.4 s)", ["step", "seconds"], rows, ratio_of=1)
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    worker = context.Process(target=_big_case, args=(queue,))
    worker.start()
    pixels, thesis, refined, peak = queue.get()
    worker.join()
    print_table(f"Speed, 1800 x 1200, {pixels} stroke pixels in 20 strokes (thesis: 432 s)",
                ["step", "seconds", "peak memory MB (whole process)"],
                [["DeepProp: learn + estimate + post-process", thesis, peak],
                 ["DeepProp + GrabCut refinement", refined, peak]])


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="bench_propagation")
    parser.add_argument("--data", type=Path, help="the shared data folder (with grabcut/ and "
                        "colorization/); without it only the speed benchmark runs")
    parser.add_argument("--only", choices=("quality", "colorization", "speed"))
    parser.add_argument("--limit", type=int, help="first N GrabCut images only")
    args = parser.parse_args(argv)
    if args.data and args.only in (None, "quality"):
        quality(args.data, args.limit)
    if args.data and args.only in (None, "colorization"):
        colorization(args.data)
    if args.only in (None, "speed"):
        speed()
