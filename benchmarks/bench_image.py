"""Image I/O: patina.image.load/save against OpenCV and Pillow on the same files."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2
import numpy as np
from _common import print_table, timeit
from PIL import Image

from patina import image


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="bench image")
    parser.add_argument("--size", type=int, default=2048, help="square image side (pixels)")
    args, _ = parser.parse_known_args(argv)
    rng = np.random.default_rng(0)
    data = rng.random((args.size, args.size, 3), dtype=np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for bits in (8, 16):
            path = Path(tmp) / f"img{bits}.png"
            t_save, _ = timeit(lambda p=path, b=bits: image.save(p, data, bits=b), repeat=2)
            raw = np.round(data * (255 if bits == 8 else 65535)).astype(
                np.uint8 if bits == 8 else np.uint16)[:, :, ::-1]
            t_cv2_save, _ = timeit(lambda p=path, r=raw: cv2.imwrite(str(p), r), repeat=2)
            t_load, _ = timeit(lambda p=path: image.load(p), repeat=2)
            t_cv2, _ = timeit(lambda p=path: cv2.imread(str(p), cv2.IMREAD_UNCHANGED), repeat=2)
            t_pil, _ = timeit(lambda p=path: np.asarray(Image.open(p)), repeat=2)
            rows += [
                (f"patina load {bits}-bit", t_load, t_save),
                (f"cv2 imread/imwrite {bits}-bit", t_cv2, t_cv2_save),
                (f"PIL open (8-bit only) {bits}-bit", t_pil, float("nan")),
            ]
        print_table(f"PNG I/O, {args.size} x {args.size} RGB (seconds, best of 2)",
                    ["reader", "load s", "save s"], rows, ratio_of=1)


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
