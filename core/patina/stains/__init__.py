"""Water-flow stains on photographs of walls (thesis chapter 3).

Particles (water droplets) are emitted along source lines, run down the
wall under gravity, are slowed and scattered by the luminance variations
of the photograph (its cracks and joints), soak into the wall, and carry
and lay down deposit, after Dorsey et al.'s model as the thesis modifies
it (§3.2). A control mesh (a cubic Bézier patch, §3.2.2) sets the wall's
perspective, so that streaks get narrower and fainter where it recedes.

:func:`water_stains` runs it all.

- :mod:`.params`: :class:`StainParameters`, the six parameters (from
  :mod:`patina.specs.stains`), and the model's fixed constants.
- :mod:`.simulate`: :class:`.simulate.Simulation`, the step-by-step core (§3.2).
- :mod:`.displacement`: displacement from the luminance variations (Eqs. 3.5-3.7).
- :mod:`.mesh`: the control mesh, a cubic Bézier patch and its grid (§3.2.2).
- :mod:`.render`: the stain layer and the composited photograph.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image import luminance
from ..inputs.polyline import clip_polyline
from ..progress import Progress, check_progress, report
from ..validate import CONVERSION_ERRORS, as_image, check_options, check_parameters, check_seed
from .mesh import control_points, identity_grid, mesh_grid
from .params import SPEC, StainParameters
from .render import DEFAULT_COLOR, composite, parse_color, pick_color, stain_layer

__all__ = ["StainParameters", "StainResult", "water_stains"]

@dataclass(frozen=True)
class StainResult:
    """What :func:`water_stains` returns.

    Attributes
    ----------
    density : (H, W) float32 ndarray
        Deposit density, >= 0 (0 where no water flowed). Alpha is
        ``1 - exp(-density)``.
    layer : (H, W, 4) float32 ndarray
        The stain as an RGBA layer: the deposit colour everywhere, alpha from
        the density. Put on the untouched photograph in the ``blend`` mode
        (multiply for the default model, normal for the thesis's), it gives
        ``composite``.
    composite : (H, W, C) float32 ndarray
        The photograph with the stain, same channels as the input; an
        input alpha channel is passed through unchanged.
    color : (3,) float32 ndarray
        The deposit colour used (RGB in [0, 1]).
    blend : str
        How ``layer`` goes onto the photograph to give ``composite``:
        ``"multiply"`` (realistic model) or ``"normal"`` (thesis model).
    particles : int
        Number of particles emitted.
    steps : int
        Number of time steps run.
    params : StainParameters
        The six parameters used.
    seed : int
        The seed used (the drawn one when ``seed=None`` was given).
    """

    density: np.ndarray
    layer: np.ndarray
    composite: np.ndarray
    color: np.ndarray
    blend: str
    particles: int
    steps: int
    params: StainParameters
    seed: int


def _polylines(lines: object, name: str, shape: tuple[int, int], *, inside: bool
               ) -> list[np.ndarray]:
    """Validate control lines: a sequence of (n >= 2, 2) finite arrays with length > 0;
    ``inside``: clipped at the image's area (each line must cross it)."""
    if isinstance(lines, np.ndarray) and lines.ndim == 2:
        lines = [lines]
    if isinstance(lines, str) or not isinstance(lines, Sequence | np.ndarray):
        raise InputError(name, "a list of N x 2 polylines (x, y) in pixels", lines)
    height, width = shape
    out = []
    for k, line in enumerate(lines):
        label = f"{name}[{k}]"
        try:
            points = np.array(line, dtype=np.float64)
        except CONVERSION_ERRORS:
            raise InputError(label, "an N x 2 polyline (x, y) in pixels", line) from None
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise InputError(label, "an N x 2 polyline with N >= 2", points)
        if not np.all(np.isfinite(points)):
            raise InputError(label, "finite coordinates", points)
        if not np.any(points[1:] != points[:-1]):  # (a difference could overflow)
            raise InputError(label, "a line of non-zero length", points.tolist())
        if not inside or (points[:, 0].min() >= -0.5 and points[:, 0].max() <= width - 0.5
                          and points[:, 1].min() >= -0.5 and points[:, 1].max() <= height - 0.5):
            out.append(points)  # a terminal line (clipped where drawn), or inside the image
            continue
        # Clipped at the image's area, as terminal lines are where they are drawn: the
        # parts of a source line (an SVG arc, say) that leave the image emit nothing.
        pieces = [p for p in clip_polyline(points, (-0.5, -0.5, width - 0.5, height - 0.5))
                  if np.any(p[1:] != p[:-1])]
        if not pieces:
            raise InputError(label, f"a line crossing the {width} x {height} image",
                             points.tolist())
        out += pieces
    return out


def water_stains(
    image: np.ndarray,
    sources: Sequence[np.ndarray],
    terminals: Sequence[np.ndarray] = (),
    *,
    mesh: object = None,
    params: StainParameters | None = None,
    water_amount: float | None = None,
    particle_size: float | None = None,
    absorptivity: float | None = None,
    roughness: float | None = None,
    deposition_amount: float | None = None,
    resolvability: float | None = None,
    color: str | Sequence[float] | None = None,
    color_at: Sequence[float] | None = None,
    seed: int | None = 0,
    progress: Progress = None,
    preview: Callable[[np.ndarray], None] | None = None,
    model: str = SPEC["model"].default,
) -> StainResult:
    """Add water-flow stains running down from source lines (thesis chapter 3).

    Parameters
    ----------
    image : (H, W) or (H, W, C) array_like, C in {1, 3, 4}
        The photograph, float in [0, 1] or 8/16-bit integers. Not modified.
    sources : sequence of (N, 2) array_like
        Source lines, polylines of (x, y) pixel coordinates crossing the
        image (x, y in [-0.5, W - 0.5] x [-0.5, H - 0.5]; the parts outside it
        are clipped off); particles start at random points along them
        (§3.1.1). A single (N, 2) ndarray is taken as one line.
    terminals : sequence of (N, 2) array_like, optional
        Terminal lines: a particle is removed when its footprint touches
        one. They may extend beyond the image.
    mesh : array_like, optional
        The control mesh (§3.2.2) in pixels: 4 corners in the order
        top-left, top-right, bottom-right, bottom-left, or 16 points row by
        row (top row first, each row left to right). Gravity runs from its
        top row to its bottom row; particles leaving it are removed. None
        (default): the image's own pixel grid, gravity straight down.
        ``patina.stains.mesh.control_points(corners, (H, W))`` gives the 16
        points that 4 corners imply (the homography of the default grid), to
        move individually and pass back.
    params : StainParameters, optional
        The six parameters together; default ``StainParameters()``.
    water_amount, particle_size, absorptivity, roughness, deposition_amount, resolvability
        The six parameters one by one; see :class:`StainParameters` for
        meaning, ranges and defaults. One given here overrides that field of
        ``params``; None keeps it.
    color : str or (3,) sequence, optional
        Deposit colour, ``'#rrggbb'`` or RGB in [0, 1]. Default: a dirty-water
        brown ``'#4b3f30'``.
    color_at : (x, y), optional
        Take the deposit colour from the image here instead (mean of 3 x 3
        pixels). Not together with ``color``.
    seed : int or None, default 0
        Seed of the random emission and scattering; the same seed gives the
        same result. None draws a fresh seed, recorded in the result's ``seed``.
    progress : callable (fraction, message), optional
        Called after every preview step (16 time steps of all particles);
        may raise :class:`patina.Cancelled` to stop.
    preview : callable (density), optional
        Called after every preview step with the deposit density so far, an
        (H, W) float32 read-only view (copy it to keep it), so a host can
        show the stain growing: ``stain_layer(density, colour)`` of
        :mod:`patina.stains.render` turns it into a layer.
    model : {"realistic", "thesis"}
        ``"thesis"``: a faithful reading of §3.2 (uniform emission along the
        sources, one particle size, Eqs. 3.1-3.7 with the thesis's
        simplifications, the load left where a particle stops, the deposit
        colour blended normally). ``"realistic"``: the same model with the
        extensions described in :mod:`patina.stains.simulate` (drips of
        varied sizes, soft footprints, narrowing droplets, roughness that
        steers at any resolution, pooling at terminal lines and ledges, a
        wall that fills up) and grime that multiplies the wall's colour.

    Returns
    -------
    StainResult
        ``density``, ``layer`` (RGBA), ``composite`` and what was used.

    Raises
    ------
    InputError
        A bad image; no source line, a line that is not an N x 2 polyline, of
        zero length, or (for sources) outside the image; sources entirely off
        the mesh; a mesh with the wrong number of points, collinear corners
        or a fold; ``params`` not a :class:`StainParameters`; a parameter out
        of range; ``color`` and ``color_at`` together, a bad colour or a point
        outside the image; a bad seed, progress or preview.
    Cancelled
        Raised by ``progress``; nothing is returned.

    Examples
    --------
    >>> import numpy as np, patina
    >>> wall = np.full((64, 48, 3), 0.7, np.float32)
    >>> result = patina.water_stains(wall, [np.array([[8.0, 4.0], [40.0, 4.0]])])
    >>> result.layer.shape, bool(result.density.max() > 0)
    ((64, 48, 4), True)
    >>> wetter = patina.StainParameters(absorptivity=0.1)
    >>> used = patina.water_stains(wall, [np.array([[8.0, 4.0], [40.0, 4.0]])], params=wetter,
    ...                            water_amount=100).params
    >>> used.absorptivity, used.water_amount, used.roughness
    (0.1, 100.0, 5.0)
    """
    # Measured peak: about 48 bytes per pixel besides the image's float32 copy (fields,
    # density, layer, composite); refuse up front what cannot fit rather than fail part-way.
    img = as_image(image, working_set=48 + 4 * 4)
    model = check_parameters(SPEC, {"model": model})["model"]
    height, width = img.shape[:2]
    params = check_options(StainParameters, params, "params", {
        "water_amount": water_amount, "particle_size": particle_size,
        "absorptivity": absorptivity, "roughness": roughness,
        "deposition_amount": deposition_amount, "resolvability": resolvability})
    source_lines = _polylines(sources, "sources", (height, width), inside=True)
    if not source_lines:
        raise InputError("sources", "at least one source line", sources)
    terminal_lines = _polylines(terminals, "terminals", (height, width), inside=False)
    seed = check_seed(seed)
    progress = check_progress(progress)
    if preview is not None and not callable(preview):
        raise InputError("preview", "None or a callable (density)", preview)
    if color is not None and color_at is not None:
        raise InputError("color_at", "not given together with color", color_at)
    rgb = pick_color(img, color_at) if color_at is not None else \
        parse_color(DEFAULT_COLOR if color is None else color)
    grid = identity_grid(height, width) if mesh is None else \
        mesh_grid(control_points(mesh, (height, width)), height, width)
    report(progress, 0.0, "preparing")
    from .simulate import Simulation  # numba compiles on import: not for `patina --help`

    sim = Simulation.start(luminance(img), source_lines, terminal_lines, grid, params, seed,
                           model)
    if sim.particles == 0:
        raise InputError("sources", "source lines on the control mesh",
                         f"{len(source_lines)} line(s) entirely off it")
    while not sim.done:
        sim.advance()
        report(progress, 0.95 * sim.fraction, f"step {sim.step}: {sim.alive} particles flowing")
        if preview is not None:
            view = sim.density.view()
            view.flags.writeable = False
            preview(view)
    sim.release()
    density = sim.density
    layer = stain_layer(density, rgb)
    blend = "multiply" if model == "realistic" else "normal"
    out = composite(img, layer, blend=blend, out=img)
    report(progress, 1.0, "done")
    return StainResult(density, layer, out, rgb, blend, sim.particles, sim.step, params, seed)
