"""``patina demo``: every method on the bundled samples; a contact sheet of input/result pairs."""

from __future__ import annotations

import argparse
import importlib
from typing import TYPE_CHECKING

from .. import commands
from ..errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from ._panels import Panel


def method_panels(progress=None) -> list[Panel]:
    """Panels from the ``demo(progress)`` of each module of :data:`patina.commands.DEMOS`."""
    from ..progress import subrange

    demos = [importlib.import_module(f"{commands.__name__}.{name}") for name in commands.DEMOS]
    panels: list[Panel] = []
    for i, module in enumerate(demos):
        panels += module.demo(subrange(progress, i / len(demos), (i + 1) / len(demos)))
    return panels


def _fit(array: np.ndarray, cell: int):
    """The array as a Pillow image scaled (up or down) to fit a ``cell`` square."""
    import numpy as np
    from PIL import Image

    from ..image import to_rgb

    im = Image.fromarray(np.round(to_rgb(array) * 255).astype(np.uint8))
    scale = cell / max(im.size)
    size = (max(1, round(im.width * scale)), max(1, round(im.height * scale)))
    return im.resize(size, Image.Resampling.LANCZOS)


def contact_sheet(panels: list[Panel], *, cell: int = 320, pairs: int = 2) -> np.ndarray:
    """Lay panels out as pairs, ``pairs`` to a row: the input with its controls, the result.

    Each pair has the panel's title above it and a caption under each half
    (``input + strokes`` or ``input + control lines``; ``result``).
    """
    import numpy as np
    from PIL import Image, ImageDraw, ImageFont

    gap, title_h, caption_h = 12, 26, 22
    pair_w = 2 * cell + gap
    cells = [[(_fit(p.before(), cell), f"input + {p.controls_label}"),
              (_fit(p.result, cell), "result")] for p in panels]
    rows = [cells[i:i + pairs] for i in range(0, len(cells), pairs)]
    heights = [title_h + max(im.height for pair in row for im, _ in pair) + caption_h + gap
               for row in rows]
    sheet = Image.new("RGB", (pairs * pair_w + (pairs + 1) * gap, sum(heights) + gap),
                      (32, 32, 32))
    draw = ImageDraw.Draw(sheet)
    title_font, caption_font = ImageFont.load_default(size=17), ImageFont.load_default(size=13)
    y0 = gap
    for r, row in enumerate(rows):
        for c, pair in enumerate(row):
            x0 = gap + c * (pair_w + gap)
            draw.text((x0, y0), panels[r * pairs + c].title, fill=(240, 240, 240),
                      font=title_font)
            for j, (im, caption) in enumerate(pair):
                cx = x0 + j * (cell + gap) + (cell - im.width) // 2
                sheet.paste(im, (cx, y0 + title_h))
                draw.text((cx + 2, y0 + title_h + im.height + 4), caption, fill=(190, 190, 190),
                          font=caption_font)
        y0 += heights[r]
    return np.asarray(sheet, dtype=np.float32) / 255.0


def _slug(title: str) -> str:
    return "_".join("".join(c if c.isalnum() else " " for c in title.lower()).split())


def run(args: argparse.Namespace) -> int:
    from ..progress import subrange
    from ._common import Outputs, progress_bar

    outputs = Outputs()
    out = outputs.folder("--out", args.out)
    sheet_path = out / "contact_sheet.png"
    if sheet_path.is_dir():
        raise InputError("--out", "a file to write, not a folder", str(sheet_path))
    with progress_bar(args, "demo") as progress:
        panels = method_panels(subrange(progress, 0.0, 1.0))
    for i, panel in enumerate(panels):
        outputs.add("--out", panel.before(), name=f"{i:02d}_{_slug(panel.title)}_input.png")
        outputs.add("--out", panel.result, name=f"{i:02d}_{_slug(panel.title)}.png")
    outputs.add("--out", contact_sheet(panels), name=sheet_path.name)
    outputs.commit()
    print(f"wrote {len(panels)} inputs and results and {sheet_path}")
    return 0


def register(sub) -> None:
    parser = sub.add_parser("demo", help="run every method on the bundled samples",
                            description="Run every available method on bundled sample images "
                            "and write the results and a contact sheet.")
    parser.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)
