"""``patina weather``, ``deweather`` and ``weather-transfer``: weathering with geometric details.

Thesis chapter 4: a least- and a most-weathered sample inside a region of
interest give each pixel a weathering degree; moving the degrees changes
the reflectance and adds (or smooths away) the weathered surface's fine
shading.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..errors import InputError
from ..specs import Spec, add_options
from ..specs.weathering import SPEC, TRANSFER
from ._common import Outputs, progress_bar

if TYPE_CHECKING:
    import numpy as np

    from ._panels import Panel


def _sample(text: str | None, name: str) -> np.ndarray | None:
    """``X,Y`` (a point) or ``"x,y x,y ..."`` (a stroke whose pixels are averaged)."""
    import numpy as np

    from ..inputs import parse_polyline

    if text is None:
        return None
    parts = [p for p in text.replace(",", " ").split() if p]
    if len(parts) == 2:
        try:
            return np.array([float(parts[0]), float(parts[1])])
        except ValueError:
            raise InputError(name, "a point X,Y or a stroke \"x,y x,y ...\"", text) from None
    return parse_polyline(text, name)


def _rect(text: str) -> tuple[float, float, float, float]:
    """argparse type: ``X0,Y0,X1,Y1``."""
    try:
        values = tuple(float(v) for v in text.replace(",", " ").split())
        if len(values) != 4:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X0,Y0,X1,Y1, got {text!r}") from None
    return values  # type: ignore[return-value]


def _common_options(args: argparse.Namespace) -> dict:
    return {"geometric_details": args.geometric_details, "seed": args.seed,
            "sample_rect": args.sample_rect if args.sample_rect is not None else "auto",
            "threshold": args.threshold}


def _outputs(args: argparse.Namespace, inputs: list[str | None]) -> Outputs:
    """--out and --degree, checked before any work."""
    outputs = Outputs(inputs=inputs)
    outputs.file("--out", args.out)
    outputs.file("--degree", args.degree)
    return outputs


def _write(args: argparse.Namespace, result, outputs: Outputs) -> None:
    outputs.add("--out", result.image)
    if args.degree:
        outputs.add("--degree", result.degree, bits=16)
    outputs.commit()
    if not args.quiet:
        changed = float((result.degree != result.initial_degree).mean())
        print(f"mean degree {result.initial_degree.mean():.3f} -> {result.degree.mean():.3f} "
              f"({100 * changed:.1f} % of pixels moved): wrote {args.out}")


def run(args: argparse.Namespace) -> int:
    from ..image import load_as
    from ..inputs import read_mask
    from ..weathering import deweather, weather

    outputs = _outputs(args, [args.image, args.roi, args.brush])
    image = load_as(args.image, "image")
    roi = read_mask(args.roi, like=image.shape[:2], name="--roi")
    brush = read_mask(args.brush, like=image.shape[:2], name="--brush") if args.brush else None
    method = weather if args.command == "weather" else deweather
    with progress_bar(args, args.command) as progress:
        result = method(image, roi, _sample(args.least, "--least"),
                        _sample(args.most, "--most"), amount=args.amount, brush=brush,
                        progress=progress, **_common_options(args))
    _write(args, result, outputs)
    return 0


def run_transfer(args: argparse.Namespace) -> int:
    from ..image import load_as
    from ..inputs import read_mask
    from ..weathering import weathering_transfer

    outputs = _outputs(args, [args.image, args.roi, args.exemplar, args.exemplar_roi,
                              args.brush])
    image = load_as(args.image, "image")
    exemplar = load_as(args.exemplar, "--exemplar")
    roi = read_mask(args.roi, like=image.shape[:2], name="--roi")
    exemplar_roi = read_mask(args.exemplar_roi, like=exemplar.shape[:2], name="--exemplar-roi")
    brush = read_mask(args.brush, like=image.shape[:2], name="--brush") if args.brush else None
    with progress_bar(args, "weather-transfer") as progress:
        result = weathering_transfer(
            image, roi, exemplar, exemplar_roi, _sample(args.exemplar_least, "--exemplar-least"),
            _sample(args.exemplar_most, "--exemplar-most"), least=_sample(args.least, "--least"),
            most=_sample(args.most, "--most"), amount=args.amount, brush=brush,
            synthesize_degree=args.synthesize_degree, progress=progress,
            **_common_options(args))
    _write(args, result, outputs)
    return 0


def _add_common(parser: argparse.ArgumentParser, spec: Spec) -> None:
    add_options(parser, spec, ("amount",))
    details = parser.add_mutually_exclusive_group()
    details.add_argument("--geometric-details", action="store_true",
                         default=spec["geometric_details"].default,
                         help=spec["geometric_details"].help_text() + " (the default)")
    details.add_argument("--no-details", dest="geometric_details", action="store_false",
                         help="reflectance only (Bandeira and Walter), no geometric details")
    parser.add_argument("--brush", metavar="KW.png",
                        help="painted weathering factor K_w (white = full speed, black = none)")
    parser.add_argument("--sample-rect", type=_rect, metavar="X0,Y0,X1,Y1",
                        help="where the fine shading is sampled (default: a square around the "
                        "most-weathered sample, or the least-weathered one for deweathering)")
    add_options(parser, SPEC, ("threshold",))
    parser.add_argument("--degree", metavar="D.png", help="16-bit grey map of the new degrees")
    parser.add_argument("--out", required=True, metavar="OUT.png", help="the result")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def _add_material(parser: argparse.ArgumentParser, prefix: str, region: str, *,
                  required: bool) -> None:
    """--PREFIXroi (always required) and the --PREFIXleast / --PREFIXmost samples."""
    parser.add_argument(f"--{prefix}roi", required=True, metavar="MASK.png",
                        help=f"{region} (white = inside)")
    for which in ("least", "most"):
        parser.add_argument(f"--{prefix}{which}", required=required, metavar="X,Y",
                            help=f'{which}-weathered point, or a stroke "x,y x,y ..."'
                            + ("" if required else " (optional, both or neither)"))


def register(sub) -> None:
    for name, verb in (("weather", "Weather"), ("deweather", "Deweather")):
        parser = sub.add_parser(
            name, help=f"{verb.lower()} a region, with geometric details",
            description=f"{verb} a region of a photograph (Endo 2017, chapter 4): degrees "
            "between a least- and a most-weathered sample move, the reflectance follows the "
            "appearance map and the fine shading of the weathered surface is "
            + ("added" if name == "weather" else "smoothed away") + ".")
        parser.add_argument("image", help="input photograph")
        _add_material(parser, "", "region of interest", required=True)
        _add_common(parser, SPEC)
        parser.set_defaults(func=run, command=name)
    parser = sub.add_parser(
        "weather-transfer", help="weather an object with another photo's weathering",
        description="Transfer the weathering of an exemplar photograph (its fine shading, "
        "mask and appearance map) onto a target region (Endo 2017, §4.3).")
    parser.add_argument("image", help="target photograph")
    parser.add_argument("--exemplar", required=True, metavar="EX.png",
                        help="the photograph with the weathering")
    _add_material(parser, "exemplar-", "the weathered material's region in the exemplar",
                  required=True)
    _add_material(parser, "", "target region", required=False)
    degree = parser.add_mutually_exclusive_group()
    degree.add_argument("--synthesize-degree", action="store_true", default=None,
                        help="start from the exemplar's degree map synthesised over the target "
                        "(default without --least/--most)")
    degree.add_argument("--no-synthesize-degree", dest="synthesize_degree",
                        action="store_false", help="start from the target's own degrees")
    _add_common(parser, TRANSFER)
    parser.set_defaults(func=run_transfer)


def _disc(shape: tuple[int, int], cx: float, cy: float, radius: float) -> np.ndarray:
    import numpy as np

    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return (((xx - cx) ** 2 + (yy - cy) ** 2) <= radius**2).astype(np.float32)


def _whole(shape: tuple[int, int]) -> np.ndarray:
    import numpy as np

    return np.ones(shape, np.float32)


def _inset(shape: tuple[int, int], margin: int = 4) -> np.ndarray:
    """The whole frame less ``margin`` pixels all round."""
    import numpy as np

    return np.pad(np.ones((shape[0] - 2 * margin, shape[1] - 2 * margin), np.float32), margin)


def rough_spot(shape: tuple[int, int], centre: tuple[float, float], radius: float, seed: int,
               soft: float = 1.5) -> np.ndarray:
    """A rough round spot (alpha in [0, 1]): a disc whose radius wanders by about 30 %."""
    import numpy as np

    height, width = shape
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:height, :width].astype(np.float64)
    angle = np.arctan2(yy - centre[1], xx - centre[0])
    wobble = sum(rng.normal(0, 0.3 / k) * np.cos(k * angle + rng.uniform(0, 2 * np.pi))
                 for k in range(2, 7))
    r = np.hypot(xx - centre[0], yy - centre[1]) / (radius * (1 + wobble))
    return np.clip((1 - r) * radius / soft + 0.5, 0, 1).astype(np.float32)


def paste_shaded(clean: np.ndarray, texture: np.ndarray, alpha: np.ndarray,
                 centre: tuple[float, float] = (0, 0)) -> np.ndarray:
    """``texture`` (tiled, its middle on ``centre``) pasted into ``clean`` with ``alpha``.

    The paste is lit by the clean photo's shading, its luminance over its mean
    (Eq. 4.1's S with one reflectance for the clean material), so grooves and
    gradients darken it as they darken the clean surface: one clean material
    with one weathered spot whose degree map (``alpha``) is known.
    """
    import numpy as np

    height, width = clean.shape[:2]
    reps = (int(np.ceil(height / texture.shape[0])) + 1,
            int(np.ceil(width / texture.shape[1])) + 1, 1)
    shift = (int(centre[1] - texture.shape[0] // 2), int(centre[0] - texture.shape[1] // 2))
    tiled = np.roll(np.tile(texture[:, :, :3], reps), shift, axis=(0, 1))[:height, :width]
    lum = clean[:, :, :3] @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    shade = (lum / max(float(lum.mean()), 1e-3))[:, :, None]
    mixed = clean[:, :, :3] * (1 - alpha[:, :, None]) + tiled * shade * alpha[:, :, None]
    return np.clip(mixed, 0, 1).astype(np.float32)


def _rusty_siding() -> np.ndarray:
    """The bundled white siding with a rust spot pasted on it (issue 21's plain case)."""
    from ..samples import load_sample

    siding = load_sample("white_siding")[SIDING["crop"][0]:SIDING["crop"][1],
                                          SIDING["crop"][2]:SIDING["crop"][3]]
    spot = rough_spot(siding.shape[:2], SIDING["most"], 36, seed=2)
    return paste_shaded(siding, load_sample("rust_texture"), spot, SIDING["most"])


# The demo's scenes, on crops of the bundled samples (crop = y0, y1, x0, x1 of the sample;
# region and picks in the crop's pixels).
GEAR = {"title": "rusty gear", "sample": "wool_mill_machine", "crop": (190, 350, 5, 165),
        "roi": lambda shape: _disc(shape, 80, 80, 72), "least": (38, 57), "most": (73, 48),
        "amounts": (("weather", 0.85), ("deweather", 0.8))}
BARK = {"title": "lichen on bark", "sample": "mossy_bark", "crop": (60, 420, 120, 480),
        "roi": lambda shape: _whole(shape), "least": (110, 320),
        "most": (172, 92), "amounts": (("weather", 0.3), ("deweather", 0.8))}
# One clean material with one weathered spot, at 1:1 in the demo's 320-pixel cells.
SIDING = {"title": "rust on white siding", "image": _rusty_siding, "crop": (200, 440, 80, 400),
          "roi": _inset,
          "least": (40, 40), "most": (200, 130),
          "amounts": (("weather", 0.6),)}
REGION_COLOR, LEAST_COLOR, MOST_COLOR = (255, 220, 0), (0, 230, 255), (255, 40, 200)


def controls_overlay(roi: np.ndarray, least: tuple[float, float],
                     most: tuple[float, float]) -> np.ndarray:
    """The region's outline (yellow) and the least (cyan) and most (magenta) picks, RGBA."""
    import cv2
    import numpy as np
    from PIL import Image, ImageDraw

    height, width = roi.shape
    canvas = Image.new("RGBA", (width, height), (0, 0, 0, 0))
    draw = ImageDraw.Draw(canvas)
    stroke = max(1, round(max(roi.shape) / 200))
    contours, _ = cv2.findContours((roi > 0).astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    for contour in contours:
        points = [(float(x), float(y)) for x, y in contour[:, 0]]
        if len(points) > 1:
            draw.line([*points, points[0]], fill=(*REGION_COLOR, 255), width=stroke)
    radius = max(3, round(max(roi.shape) / 60))
    for (x, y), color in ((least, LEAST_COLOR), (most, MOST_COLOR)):
        draw.ellipse((x - radius, y - radius, x + radius, y + radius), outline=(0, 0, 0, 200),
                     width=stroke + 2)
        draw.ellipse((x - radius, y - radius, x + radius, y + radius),
                     outline=(*color, 255), width=stroke)
    return np.asarray(canvas, dtype=np.float32) / 255.0


def demo_panels(scene: dict, progress=None) -> list[Panel]:
    """Weathered and deweathered, reflectance only (Bandeira and Walter's appearance map,
    on this session's degrees) and with details."""
    from ..progress import subrange
    from ..samples import load_sample
    from ..weathering import WeatheringSession
    from ._panels import Panel

    y0, y1, x0, x1 = scene["crop"]
    image = scene["image"]() if "image" in scene else load_sample(scene["sample"])[y0:y1, x0:x1]
    roi = scene["roi"](image.shape[:2])
    controls = controls_overlay(roi, scene["least"], scene["most"])
    panels = []
    for i, details in enumerate((False, True)):
        session = WeatheringSession(image, roi, scene["least"], scene["most"],
                                    geometric_details=details,
                                    progress=subrange(progress, i / 2, (i + 1) / 2))
        label = "with details" if details else "reflectance only (--no-details)"
        for mode, amount in scene["amounts"]:
            panels.append(Panel(f"{mode}: {scene['title']}, {amount:g}, {label}", image,
                                controls, session.set_amount(amount, mode=mode),
                                "region, least and most weathered"))
    return panels


def concrete_region(image: np.ndarray) -> np.ndarray:
    """The fig-bowl sample's concrete: everything but the (saturated) bowl and a margin."""
    import cv2
    import numpy as np
    from scipy import ndimage

    saturated = cv2.cvtColor(image[:, :, :3], cv2.COLOR_RGB2HSV)[:, :, 1] > 0.45
    bowl = ndimage.binary_fill_holes(ndimage.binary_closing(saturated, iterations=3))
    return (~ndimage.binary_dilation(bowl, iterations=4)).astype(np.float32)


def transfer_panels(progress=None) -> list[Panel]:
    """The bark's lichen transferred onto concrete (§4.3), with and without details."""
    from ..progress import subrange
    from ..samples import load_sample
    from ..weathering import WeatheringSession
    from ._panels import Panel

    y0, y1, x0, x1 = BARK["crop"]
    bark = load_sample(BARK["sample"])[y0:y1, x0:x1]
    target = load_sample("fig_bowl")
    roi = concrete_region(target)
    controls = controls_overlay(roi, (-100, -100), (-100, -100))  # the region only
    panels = []
    for i, details in enumerate((False, True)):
        session = WeatheringSession.transfer(
            target, roi, bark, BARK["roi"](bark.shape[:2]), BARK["least"], BARK["most"],
            geometric_details=details, progress=subrange(progress, i / 2, (i + 1) / 2))
        label = "with details" if details else "reflectance only (--no-details)"
        panels.append(Panel(f"weather-transfer: lichen from the bark onto concrete, {label}",
                            target, controls, session.set_amount(TRANSFER_AMOUNT),
                            "target region"))
    return panels


TRANSFER_AMOUNT = 0.3


def demo(progress=None) -> list[Panel]:
    """Rust on siding and on a gear, lichen on bark, de/weathered and transferred."""
    from ..progress import subrange

    return demo_panels(SIDING, subrange(progress, 0.0, 0.25)) + \
        demo_panels(GEAR, subrange(progress, 0.25, 0.5)) + \
        demo_panels(BARK, subrange(progress, 0.5, 0.8)) + \
        transfer_panels(subrange(progress, 0.8, 1.0))
