"""Contact sheets of segmentations on named GrabCut images, to look at what the numbers say.

    python benchmarks/segment_panels.py --data ../shared/data --names 24077,person2,326038 \
        --out panels [--scribbles set1|robot]

For each image, one PNG of six tiles, each with its F1 (the quality
benchmark's, 128 band ignored): the strokes on the image (label 0, the
foreground, in red; label 1 in blue), the ground truth, the network's map of
label 0 (§6.3.1, before any fusion), DeepProp's default ``segment``,
DeepProp alone (``FusionOptions(refine=False)``) and cv2.grabCut initialised from the same
strokes as the benchmark's. The selected region is shown at full brightness,
the rest dimmed. Not part of ``run.py``: it writes pictures, it times nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_propagation import _COLORS, _f1, _grabcut, _grabcut_items

from patina.image import save
from patina.inputs import Scribbles
from patina.propagation import FusionOptions, Propagator

_STROKE_RGB = np.array([[1.0, 0.0, 0.0], [0.0, 0.3, 1.0]], np.float32)
_DIM = 0.35  # brightness of the pixels outside the selection


def _tile(image: np.ndarray, strokes: np.ndarray, selected: np.ndarray | None,
          caption: str) -> np.ndarray:
    """``image`` with the pixels outside ``selected`` dimmed, the strokes drawn and a caption."""
    out = image.copy() if selected is None else np.where(selected[..., None], image,
                                                          _DIM * image)
    on = strokes >= 0
    out[on] = _STROKE_RGB[strokes[on]]
    out = np.ascontiguousarray(out)
    for colour, thickness in (((0.0, 0.0, 0.0), 3), ((1.0, 1.0, 0.0), 1)):
        cv2.putText(out, caption, (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, thickness)
    return out


def panel(image: np.ndarray, strokes: np.ndarray, trimap: np.ndarray, name: str) -> np.ndarray:
    """The six tiles of one image, two rows of three, float32 RGB."""
    prop = Propagator(image).fit(Scribbles(strokes, _COLORS))
    network = prop.estimate()[:, :, 0]
    default = prop.predict().labels == 0
    prop.fusion = FusionOptions(refine=False)
    alone = prop.predict().labels == 0
    grabcut = _grabcut(image, strokes)
    grey = np.repeat(network[..., None], 3, axis=2)
    tiles = [_tile(image, strokes, None, f"{name}: strokes"),
             _tile(image, strokes, trimap == 255, "truth"),
             _tile(grey, np.full_like(strokes, -1), None, "network p(label 0)"),
             *[_tile(image, strokes, fg, f"{caption} F1 {_f1(fg, trimap)[2]:.3f}")
               for caption, fg in (("default", default), ("alone", alone),
                                   ("cv2.grabCut", grabcut))]]
    return np.vstack([np.hstack(tiles[:3]), np.hstack(tiles[3:])]).clip(0.0, 1.0)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="segment_panels")
    parser.add_argument("--data", type=Path, required=True,
                        help="the shared data folder (with grabcut/)")
    parser.add_argument("--names", required=True, help="comma-separated image names")
    parser.add_argument("--scribbles", choices=("set1", "robot"), default="set1")
    parser.add_argument("--out", type=Path, required=True, help="folder for the PNGs")
    args = parser.parse_args(argv)
    wanted = {n.strip() for n in args.names.split(",") if n.strip()}
    args.out.mkdir(parents=True, exist_ok=True)
    found = set()
    for name, image, strokes, trimap in _grabcut_items(args.data, None, args.scribbles,
                                                       wanted):
        found.add(name)
        path = args.out / f"{args.scribbles}_{name}.png"
        save(path, panel(image, strokes, trimap, name))
        print(path, flush=True)
    if wanted - found:
        raise SystemExit(f"no such GrabCut image: {', '.join(sorted(wanted - found))}")


if __name__ == "__main__":
    main(sys.argv[1:])
