"""``patina stains``: water-flow stains running down from source lines (thesis chapter 3)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..errors import InputError
from ..specs import add_options
from ..specs.stains import SPEC, USER_PARAMETERS
from ._common import hex_color, point

if TYPE_CHECKING:
    import numpy as np

    from ._panels import Panel


def mesh_points(lines: list[np.ndarray]) -> np.ndarray:
    """The mesh's points from its polylines: 4 or 16 points, a closing repeat dropped."""
    import numpy as np

    points = np.concatenate(lines) if lines else np.zeros((0, 2))
    if len(points) in (5, 17) and np.allclose(points[0], points[-1]):
        points = points[:-1]
    if len(points) not in (4, 16):
        raise InputError("mesh", "4 corner points (TL, TR, BR, BL) or 16 points row by row",
                         f"{len(points)} points")
    return points


def control_lines(args: argparse.Namespace) -> tuple[list, list, np.ndarray | None]:
    """Sources, terminals and mesh from --paths and/or --source/--terminal/--mesh."""
    from ..inputs import parse_polyline, read_paths

    sources = [parse_polyline(s, "--source") for s in args.source]
    terminals = [parse_polyline(t, "--terminal") for t in args.terminal]
    mesh = mesh_points([parse_polyline(args.mesh, "--mesh")]) if args.mesh else None
    if args.paths:
        try:
            roles = read_paths(args.paths)
        except InputError as err:  # read_paths names its argument svg; here it is --paths
            raise (err.renamed("--paths") if err.name == "svg" else err) from None
        sources += roles.get("source", [])
        terminals += roles.get("terminal", [])
        mesh_lines = roles.get("mesh", [])
        if mesh_lines:
            if mesh is not None:
                raise InputError("--mesh", "a mesh either in --paths or in --mesh", args.mesh)
            mesh = mesh_points(mesh_lines)
    if not sources:
        raise InputError("--source", "at least one source line (--source or a 'source' path "
                         "in --paths)", None)
    return sources, terminals, mesh


def run(args: argparse.Namespace) -> int:
    from ..image import load_as
    from ..stains import water_stains
    from ._common import Outputs, progress_bar

    outputs = Outputs(inputs=[args.image, args.paths])
    for option in ("--out", "--deposits", "--layer"):
        outputs.file(option, getattr(args, option[2:]))
    image = load_as(args.image, "image")
    sources, terminals, mesh = control_lines(args)
    params = {name: getattr(args, name) for name in USER_PARAMETERS}
    with progress_bar(args, "stains") as progress:
        result = water_stains(image, sources, terminals, mesh=mesh, color=args.color,
                              color_at=args.color_at, seed=args.seed, progress=progress,
                              model=args.model, **params)
    outputs.add("--out", result.composite)
    if args.deposits:
        # 16-bit density, encoded as the layer's alpha 1 - exp(-density) (density = -ln(1 - v)).
        outputs.add("--deposits", result.layer[:, :, 3], bits=16)
    if args.layer:
        outputs.add("--layer", result.layer)
    outputs.commit()
    if not args.quiet:
        print(f"{result.particles} particles, {result.steps} steps: wrote {args.out}")
    return 0


def register(sub) -> None:
    parser = sub.add_parser(
        "stains", help="add water-flow stains running down from source lines",
        description="Add water-flow stains to a photograph of a wall (Endo 2017, chapter 3). "
        "Particles start on source lines, run down under gravity, are slowed by the photo's "
        "cracks and joints, and stop at terminal lines, at the edge of the image or mesh, or "
        "when they have soaked away.")
    parser.add_argument("image", help="input photograph")
    parser.add_argument("--paths", metavar="PATHS.svg",
                        help="SVG whose paths are named source..., terminal... and mesh "
                        "(4 corner points TL TR BR BL, or 16 points row by row)")
    parser.add_argument("--source", action="append", default=[], metavar='"x,y x,y ..."',
                        help="a source line in pixels (repeatable)")
    parser.add_argument("--terminal", action="append", default=[], metavar='"x,y x,y ..."',
                        help="a terminal line in pixels (repeatable)")
    parser.add_argument("--mesh", metavar='"x,y x,y x,y x,y"',
                        help="control mesh: 4 corners TL TR BR BL, or 16 points row by row")
    parser.add_argument("--out", required=True, metavar="OUT.png", help="the stained photograph")
    parser.add_argument("--deposits", metavar="D.png",
                        help="16-bit grey deposit map, 1 - exp(-density)")
    parser.add_argument("--layer", metavar="L.png",
                        help="the stain as an RGBA layer: put on the photo in Multiply mode "
                        "(Normal for --model thesis) it gives --out")
    colour = parser.add_mutually_exclusive_group()
    # None: the core's default colour, so that --color-at can replace it.
    colour.add_argument("--color", type=hex_color, metavar=SPEC["color"].metavar,
                        help=SPEC["color"].help_text())
    colour.add_argument("--color-at", type=point, metavar="X,Y",
                        help="take the deposit colour from the image at this pixel")
    add_options(parser, SPEC, (*USER_PARAMETERS, "model"))
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.set_defaults(func=run)


def demo_scenes() -> list[tuple[str, str, dict]]:
    """The demo's (title, sample, water_stains keywords), with the default parameters."""
    import numpy as np

    tower = [np.array([[165.0, 560.0], [478.0, 560.0]])]  # under the lighthouse's gallery
    return [
        ("stains: cement blocks", "cement_blocks",
         {"sources": [np.array([[150.0, 215.0], [575.0, 200.0]])],
          "terminals": [np.array([[100.0, 420.0], [600.0, 420.0]])]}),
        ("stains: lighthouse", "lighthouse", {"sources": tower}),
        # The tower narrows upwards, as a wall seen from below recedes: the mesh follows it.
        ("stains: lighthouse, perspective mesh", "lighthouse",
         {"sources": tower, "mesh": [[161.0, 545.0], [483.0, 545.0], [530.0, 959.0],
                                     [121.0, 959.0]]}),
    ]


def demo(progress=None) -> list[Panel]:
    """Stains on the bundled wall photos, plain and with a perspective mesh."""
    from ..progress import subrange
    from ..samples import load_sample
    from ..stains import water_stains
    from ._panels import Panel, line_overlay

    scenes = demo_scenes()
    panels = []
    for i, (title, sample, kwargs) in enumerate(scenes):
        part = subrange(progress, i / len(scenes), (i + 1) / len(scenes))
        photo = load_sample(sample)
        lines = [("source", kwargs["sources"]), ("terminal", kwargs.get("terminals", []))]
        controls = line_overlay(photo.shape[:2], lines, mesh=kwargs.get("mesh"))
        result = water_stains(photo, progress=part, **kwargs).composite
        panels.append(Panel(title, photo, controls, result, "control lines"))
    return panels
