"""``patina segment``, ``colorize``, ``recolor`` and ``tone``: edit propagation from strokes."""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError
from ..specs import Spec, add_options
from ..specs.propagation import SPEC, VALUES
from ._common import Outputs, progress_bar

if TYPE_CHECKING:
    import numpy as np

    from ._panels import Panel


def _ev_list(text: str) -> list[float]:
    """argparse type: ``EV[,EV...]``."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected EV values like 1,-0.5, got {text!r}") from None


def _int_list(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected labels like 0,2, got {text!r}") from None


def _strokes(args: argparse.Namespace, image: np.ndarray):
    from ..image import load_as
    from ..inputs import read_scribbles

    try:
        if args.marked:
            return read_scribbles(marked=load_as(args.marked, "--marked"), like=image)
        return read_scribbles(strokes=load_as(args.scribbles, "--scribbles"), like=image)
    except InputError as err:
        # read_scribbles names its own arguments; here they are the options.
        option = {"marked": "--marked", "strokes": "--scribbles"}.get(err.name)
        if option is None:
            raise
        raise InputError(option, err.expected, err.got,
                         err.detail.replace("marked=", "--marked")) from None


def _start(args: argparse.Namespace) -> tuple[Outputs, np.ndarray]:
    """Check the outputs (before any work), then load the image."""
    from ..image import load_as

    outputs = Outputs(inputs=[args.image, args.scribbles, args.marked])
    outputs.file("--out", args.out)
    outputs.folder("--masks-dir", getattr(args, "masks_dir", None))
    return outputs, load_as(args.image, "image")


def _options(args: argparse.Namespace) -> dict:
    """The method's keywords from the options: its step options where one was given."""
    from ..propagation import EstimationOptions, FusionOptions

    options = {"method": args.method, "seed": args.seed}
    if args.full_resolution:
        options["estimation"] = EstimationOptions(superpixel_fraction=None)
    # --no-refine and --encoder (segment only).
    fusion = {name: getattr(args, name) for name in ("refine", "encoder")
              if getattr(args, name, SPEC[name].default) != SPEC[name].default}
    if fusion:
        options["fusion"] = FusionOptions(**fusion)
    return options


def run_segment(args: argparse.Namespace) -> int:
    outputs, image = _start(args)
    strokes = _strokes(args, image)
    from ..propagation import segment

    with progress_bar(args, "segment") as progress:
        result = segment(image, strokes, progress=progress, **_options(args))
    outputs.add("--out", result.label_image())
    if args.masks_dir:
        for k in range(strokes.n_labels):
            outputs.add("--masks-dir", result.mask(k), name=f"mask_{k}.png")
    outputs.commit()
    masks = f" and {strokes.n_labels} masks in {args.masks_dir}" if args.masks_dir else ""
    print(f"wrote {args.out}{masks}")
    return 0


def _run_image(args: argparse.Namespace, name: str, **extra) -> int:
    """colorize or recolor: one image in, one image out."""
    outputs, image = _start(args)
    strokes = _strokes(args, image)
    from .. import propagation

    with progress_bar(args, name) as progress:
        out = getattr(propagation, name)(image, strokes, progress=progress, **extra,
                                         **_options(args))
    outputs.add("--out", out)
    outputs.commit()
    print(f"wrote {args.out}")
    return 0


def run_colorize(args: argparse.Namespace) -> int:
    return _run_image(args, "colorize")


def run_recolor(args: argparse.Namespace) -> int:
    return _run_image(args, "recolor", keep=args.keep)


def run_tone(args: argparse.Namespace) -> int:
    outputs, image = _start(args)
    strokes = _strokes(args, image)
    if len(args.exposure) != strokes.n_labels:
        raise InputError("--exposure", f"{strokes.n_labels} EV values (one per stroke colour, "
                         "in order of first appearance)", ",".join(map(str, args.exposure)))
    from ..propagation import tone

    with progress_bar(args, "tone") as progress:
        out = tone(image, strokes, args.exposure, progress=progress, **_options(args))
    outputs.add("--out", out)
    outputs.commit()
    print(f"wrote {args.out}")
    return 0


def _common(parser: argparse.ArgumentParser, spec: Spec) -> None:
    parser.add_argument("image", help="input image")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--scribbles", help="RGBA stroke layer (colour strokes on transparency)")
    group.add_argument("--marked", help="the image with colour strokes painted over it "
                       "(Levin et al. style)")
    parser.add_argument("--out", required=True, help="output image")
    add_options(parser, spec, ("method",))
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    parser.add_argument("--full-resolution", action="store_true",
                        help="evaluate the network at every pixel instead of per superpixel")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def register(sub) -> None:
    parser = sub.add_parser("segment", help="region masks from colour strokes (DeepProp)",
                            description="Segment an image from colour strokes: LABELS.png "
                            "paints each pixel with its label's stroke colour.")
    _common(parser, SPEC)
    parser.add_argument("--masks-dir", help="write an 8-bit soft mask per label here")
    add_options(parser, SPEC, ("refine", "encoder"))
    parser.set_defaults(func=run_segment)

    parser = sub.add_parser("colorize", help="colorize a grey image from colour strokes",
                            description="Colorize a grey image from colour strokes.")
    _common(parser, VALUES)
    parser.set_defaults(func=run_colorize)

    parser = sub.add_parser("recolor", help="recolour regions of a colour image from strokes",
                            description="Recolour a colour image from colour strokes, "
                            "keeping its lightness.")
    _common(parser, VALUES)
    parser.add_argument("--keep", type=_int_list, default=[],
                        help="labels (0-based, in order of first appearance) whose regions "
                        "keep their colour, e.g. 0,2")
    parser.set_defaults(func=run_recolor)

    parser = sub.add_parser("tone", help="per-region exposure from strokes",
                            description="Adjust exposure per region: one EV value per stroke "
                            "colour, propagated from the strokes.")
    _common(parser, VALUES)
    exposure = VALUES["exposure"]
    parser.add_argument("--exposure", type=_ev_list, required=True,
                        help=f"{exposure.help[0].lower()}{exposure.help[1:].rstrip('.')}, each "
                        f"in {exposure.range_text()}, comma-separated, e.g. 1,-0.5")
    parser.set_defaults(func=run_tone)


def _grabcut(image: np.ndarray, scribbles) -> np.ndarray:
    """The peer on the same strokes: cv2.grabCut (5 iterations) of every label against label 0.

    GrabCut has two labels, so label 0's strokes are its background and all
    others its foreground; unstroked pixels start as probably background, its
    own start from a mask. Returns the labels (0 or 1) per pixel.
    """
    import cv2
    import numpy as np

    mask = np.full(scribbles.shape, cv2.GC_PR_BGD, np.uint8)
    mask[scribbles.labels > 0] = cv2.GC_FGD
    mask[scribbles.labels == 0] = cv2.GC_BGD
    bgr = np.ascontiguousarray(np.round(image[:, :, 2::-1] * 255).astype(np.uint8))
    cv2.setRNGSeed(0)
    cv2.grabCut(bgr, mask, None, np.zeros((1, 65)), np.zeros((1, 65)), 5,
                cv2.GC_INIT_WITH_MASK)
    return ((mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)).astype(np.int32)


def _mobile_sam(propagator, scribbles) -> np.ndarray | None:
    """The learned peer on the same strokes: MobileSAM prompted from them, each label but
    label 0 (the background) against the rest (:mod:`patina.propagation.encoder`), on its
    own pass (SAM's square input; the propagator's is unpadded); None without MobileSAM."""
    import numpy as np

    from ..image import to_rgb
    from ..propagation import mobile_sam
    from ..propagation.encoder import encoder_maps

    if propagator.encoder is None:
        return None
    embedding = mobile_sam.encode(to_rgb(propagator.image), propagator.device)
    maps, _ = encoder_maps(embedding, scribbles.labels, scribbles.n_labels, 0)
    return np.argmax(maps, axis=2)


def demo(progress=None) -> list[Panel]:
    """Each application on scikit-image's chelsea (bundled strokes) or the Levin-style rose,
    with the segmentation's peers, cv2.grabCut and (when installed) MobileSAM, on the same
    strokes beside it."""
    import numpy as np

    from ..image import load
    from ..inputs import read_scribbles
    from ..progress import subrange
    from ..propagation import Propagator, colorize, recolor, tone
    from ..samples import load_sample
    from ._panels import Panel, stroke_overlay

    cat = load_sample("chelsea")
    strokes_path = resources.files("patina") / "samples" / "chelsea_strokes.png"
    strokes = read_scribbles(strokes=load(Path(str(strokes_path))), like=cat)
    # segment()'s steps, so that the MobileSAM peer reuses the default's encoder pass.
    propagator = Propagator(cat).fit(strokes, subrange(progress, 0.0, 0.2))
    seg = propagator.predict(subrange(progress, 0.2, 0.3))
    overlay = (0.5 * cat + 0.5 * seg.label_image()).astype(np.float32)
    peer = (0.5 * cat + 0.5 * strokes.colors[_grabcut(cat, strokes)]).astype(np.float32)
    learned = _mobile_sam(propagator, strokes)
    gray = load_sample("rose_gray")
    marked = read_scribbles(marked=load_sample("rose_marked"), like=gray)
    rose = colorize(gray, marked, progress=subrange(progress, 0.3, 0.55))
    # The cat's strokes again: background (blue, label 0), fur (red), eyes (green).
    recolored = recolor(cat, strokes, keep=[0], progress=subrange(progress, 0.55, 0.8))
    toned = tone(cat, strokes, [-1.5, 0.7, 0.7], progress=subrange(progress, 0.8, 1.0))
    return [
        Panel("segment: chelsea (DeepProp)", cat, stroke_overlay(strokes), overlay),
        Panel("segment: chelsea (the peer, cv2.grabCut: fur and eyes as one foreground)", cat,
              stroke_overlay(strokes), peer),
        *([Panel("segment: chelsea (the peer, MobileSAM from 10 points per stroke colour)",
                 cat, stroke_overlay(strokes),
                 (0.5 * cat + 0.5 * strokes.colors[learned]).astype(np.float32))]
          if learned is not None else []),
        Panel("colorize: rose (DeepProp)", gray, stroke_overlay(marked), rose),
        Panel("recolor: chelsea, fur red, eyes green, background kept", cat,
              stroke_overlay(strokes), recolored),
        Panel("tone: chelsea, background -1.5 EV, cat +0.7 EV", cat, stroke_overlay(strokes),
              toned),
    ]
