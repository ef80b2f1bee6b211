"""``patina reflection-matte`` and ``reflection-composite``: reflections on water (chapter 5)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError
from ..specs import add_options
from ..specs.reflection import COMPOSITE, SPEC
from ._common import hex_color, point

if TYPE_CHECKING:
    import numpy as np

    from ._panels import Panel

#: The matte's options on the command line, in ``--help``'s order.
MATTE_OPTIONS = ("ior", "kernel", "flat", "transmission", "gradient_min")


def run_matte(args: argparse.Namespace) -> int:
    from ..image import load
    from ..inputs import read_mask
    from ..reflection import reflection_matte
    from ._common import Outputs, progress_bar

    inputs = [args.image, args.region, args.scribbles]
    outputs = Outputs(inputs=inputs)
    out = outputs.folder("--out-dir", args.out_dir)
    image = load(args.image)
    with progress_bar(args, "reflection-matte") as progress:
        matte = reflection_matte(image, read_mask(args.region, like=image.shape[:2],
                                                  name="--region"),
                                 args.scribbles, progress=progress,
                                 **{name: getattr(args, name) for name in MATTE_OPTIONS})
    try:  # all three files or none (ReflectionMatte.save), errors naming the option
        matte.save(out, inputs=inputs)
    except InputError as err:
        raise err.renamed("--out-dir") from None
    if not args.quiet:
        print(f"theta_o {matte.theta_o_deg:.1f} deg, phi {matte.phi_deg:.1f} deg, "
              f"T {json.dumps([round(float(v), 3) for v in matte.transmission])}, "
              f"kernel {matte.kernel}: wrote {out}")
    return 0


def run_composite(args: argparse.Namespace) -> int:
    from ..image import load
    from ..inputs import read_mask
    from ..reflection import ReflectionMatte, ReflectionObject
    from ._common import Outputs

    inputs = [p for p in (args.image, args.object, args.contact) if p]
    outputs = Outputs(inputs=[*inputs, Path(args.matte) / "alpha.png"])
    outputs.file("--out", args.out)
    image = load(args.image)
    matte = ReflectionMatte.load(args.matte)
    layer = load(args.object)
    if layer.shape[2] != 4:
        raise InputError("--object", "an RGBA image (the object on transparency)", args.object)
    contact = None if args.contact is None else read_mask(args.contact, like=layer.shape[:2],
                                                          name="--contact")
    result = matte.composite(image, ReflectionObject(layer, at=args.at, height=args.height,
                                                     contact=contact), blur=args.blur)
    outputs.add("--out", result)
    outputs.commit()
    if not args.quiet:
        print(f"wrote {args.out}")
    return 0


def register(sub) -> None:
    parser = sub.add_parser(
        "reflection-matte", help="split water into reflection, alpha and colour",
        description="Matte the Fresnel reflection on water or a glossy surface (Endo 2017, "
        "chapter 5): a uniform transmission colour, the reflection and the Fresnel alpha, with "
        "the camera fitted to them. Draw one green stroke on a real object above the surface "
        "and one red stroke on its reflection.")
    parser.add_argument("image", help="input photograph")
    parser.add_argument("--region", required=True, metavar="MASK.png",
                        help="the reflecting surface (white), below the objects it mirrors")
    parser.add_argument("--scribbles", required=True, metavar="S.png",
                        help="RGBA strokes: green on a real object, red on its reflection")
    parser.add_argument("--out-dir", required=True, metavar="DIR",
                        help="folder for matte.json, alpha.png and reflection.png (16-bit)")
    add_options(parser, SPEC, MATTE_OPTIONS, transmission=hex_color)
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.set_defaults(func=run_matte)

    parser = sub.add_parser(
        "reflection-composite", help="put an object on the water, with its reflection",
        description="Composite an object standing on a matted surface, with its reflection "
        "ray-traced from the matte (Endo 2017, §5.2).")
    parser.add_argument("image", help="the photograph the matte was made from")
    parser.add_argument("--matte", required=True, metavar="DIR",
                        help="folder written by reflection-matte")
    parser.add_argument("--object", required=True, metavar="OBJ.png",
                        help="the object on transparency: image-sized where it stands, or a "
                        "cut-out placed with --at")
    parser.add_argument("--at", type=point, metavar="X,Y",
                        help="pixel where the object's bottom stands (moves and scales it)")
    add_options(parser, COMPOSITE, ("height",))
    parser.add_argument("--contact", metavar="MASK.png",
                        help="stroke over the part of the object that touches the surface")
    add_options(parser, COMPOSITE, ("blur",))
    parser.add_argument("--out", required=True, metavar="OUT.png", help="the composite")
    parser.add_argument("--quiet", action="store_true", help="no summary")
    parser.set_defaults(func=run_composite)


def lighthouse_layer(height: int) -> np.ndarray:
    """The bundled lighthouse photo cut out of its blue sky, as an RGBA object ``height`` tall."""
    import cv2
    import numpy as np

    from ..samples import load_sample

    photo = load_sample("lighthouse")
    blueness = photo[:, :, 2] - np.maximum(photo[:, :, 0], photo[:, :, 1])
    alpha = np.clip(1.0 - (blueness - 0.12) / 0.15, 0.0, 1.0).astype(np.float32)
    alpha = cv2.morphologyEx(alpha, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
    _, labels = cv2.connectedComponents((alpha > 0.5).astype(np.uint8))
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1  # the tower, not sky specks
    alpha *= cv2.dilate((labels == largest).astype(np.uint8), np.ones((5, 5), np.uint8))
    rgba = np.dstack([photo, alpha])
    width = round(photo.shape[1] * height / photo.shape[0])
    return np.clip(cv2.resize(rgba, (width, height), interpolation=cv2.INTER_AREA), 0, 1)


def _lake(name: str, region, obj: tuple[int, int, int, int], mirror_top: int, at, height,
          **options) -> dict:
    """A demo scene: the green stroke over ``obj`` (rows, columns), the red one its mirror."""
    r0, r1, c0, c1 = obj
    return {"sample": name, "region": region, "green": obj,
            "red": (2 * mirror_top - r1, 2 * mirror_top - r0, c0, c1), "at": at,
            "height": height, "options": options}


def demo_scenes() -> list[dict]:
    """The four bundled lakes (640 x 400): region, strokes, options and where the object goes.

    Each lake is matted from its region and strokes alone: T and the camera
    come from the photo (:func:`patina.reflection.reflection_matte`).
    """
    import numpy as np

    rows, cols = np.mgrid[0:400, 0:640]
    pier = (rows >= 241) & ((cols < 160 - (rows - 250) * 160 / 95)
                            | (cols > 480 + (rows - 250) * 160 / 95))
    return [
        # Calm and misty: the strokes span the tree line.
        _lake("lake_darkest_hour", rows >= 266, (240, 264, 100, 470), 266, (300, 300), 110,
              flat=True),
        # The far shore's reflection lies at grazing angles (alpha near 1): the strokes
        # cannot give T, the nearer water does.
        _lake("lake_summer_1am", rows >= 269, (258, 268, 445, 640), 269, (200, 300), 110,
              flat=True),
        # Rippled water between the far shore and the boats (the stone jetty on the right
        # is not water); the ripples blur the tree line's reflection, so the strokes' edges
        # are faint (gradient_min).
        _lake("lake_evening_glow", (rows >= 153) & (rows < 191) & (cols < 470),
              (141, 152, 0, 400), 153, (250, 168), 80, kernel=9, gradient_min=0.002),
        # Fog: sky, water and reflections are one grey; the platform's dark side and its
        # reflection are the one pair.
        _lake("lake_cold_ripple", pier, (225, 239, 110, 150), 241, (45, 268), 90, kernel=5),
    ]


def scene_inputs(scene: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sample photo, its region mask and its RGBA stroke layer."""
    import numpy as np

    from ..samples import load_sample

    image = load_sample(scene["sample"])
    strokes = np.zeros((*image.shape[:2], 4), np.float32)
    for key, colour in (("green", (0, 1, 0, 1)), ("red", (1, 0, 0, 1))):
        r0, r1, c0, c1 = scene[key]
        strokes[r0:r1, c0:c1] = colour
    return image, np.asarray(scene["region"], np.float32), strokes


def demo(progress=None) -> list[Panel]:
    """Each bundled lake matted, with a lighthouse composited standing in the water."""
    import numpy as np

    from ..progress import subrange
    from ..reflection import ReflectionObject, reflection_matte
    from ._panels import Panel

    scenes = demo_scenes()
    panels = []
    for i, scene in enumerate(scenes):
        image, region, strokes = scene_inputs(scene)
        matte = reflection_matte(image, region, strokes, progress=subrange(
            progress, i / len(scenes), (i + 1) / len(scenes)), **scene["options"])
        title = scene["sample"].removeprefix("lake_").replace("_", " ")
        # The controls: the water region tinted, the two strokes over it.
        controls = np.where(strokes[:, :, 3:] > 0, strokes,
                            np.where(region[:, :, None] > 0.5,
                                     np.float32([0.2, 0.9, 1.0, 0.25]), np.float32(0)))
        obj = ReflectionObject(lighthouse_layer(scene["height"]), at=scene["at"])
        panels.append(Panel(f"reflection-matte: {title}, alpha", image, controls,
                            np.repeat(matte.alpha[:, :, None], 3, axis=2),
                            "water region and strokes"))
        panels.append(Panel(f"reflection-composite: {title}, a lighthouse", image, controls,
                            matte.composite(image, obj), "water region and strokes"))
    return panels
