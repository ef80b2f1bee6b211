"""What each method needs from a host and gives back: one job description per method.

A :class:`Job` lists its inputs (the roles of :mod:`.roles`), its parameters
(type, range, default, label) and its outputs (new layers, a selection). The
GIMP and Krita plug-ins build their procedures, dialogs and argument lists
from these descriptions, so a method becomes a filter in both hosts by adding
one entry to :data:`JOBS` and one runner in :mod:`patina.hosts.run`.

This module is standard-library only and imports nothing outside
``patina.hosts``: a host Python without numpy carries a copy of it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["JOBS", "Input", "Job", "Output", "Param", "get_job"]

#: Parameter kinds a host must be able to show.
PARAM_KINDS = ("float", "int", "bool", "choice", "color", "floats")
#: Input roles (see :mod:`.roles`).
INPUT_ROLES = ("image", "scribbles", "region", "paths")
#: Output kinds: a new layer above the source, or the host's selection.
OUTPUT_KINDS = ("layer", "selection")


@dataclass(frozen=True)
class Param:
    """One parameter of a job.

    Attributes
    ----------
    name : str
        Keyword of the method (``snake_case``); hosts derive their own spelling.
    label : str
        What the dialog shows.
    kind : str
        One of :data:`PARAM_KINDS`: ``float``, ``int``, ``bool``, ``choice`` (one of
        ``choices``), ``color`` (RGB in [0, 1]), ``floats`` (a comma-separated list,
        e.g. one value per scribble label).
    default : object
        Default value (a list of three floats for ``color``, text for ``floats``).
    low, high : float, optional
        Inclusive range of ``float`` and ``int`` parameters (and of each ``floats`` item).
    choices : tuple of (value, label)
        The values of a ``choice`` parameter with what the dialog shows.
    help : str
        One sentence for the tooltip.
    """

    name: str
    label: str
    kind: str
    default: object
    low: float | None = None
    high: float | None = None
    choices: tuple[tuple[str, str], ...] = ()
    help: str = ""

    def __post_init__(self) -> None:
        if self.kind not in PARAM_KINDS:
            raise ValueError(f"Param {self.name}: unknown kind {self.kind!r}")
        if self.kind in ("float", "int") and not self.low <= self.default <= self.high:
            raise ValueError(f"Param {self.name}: default outside [{self.low}, {self.high}]")
        if self.kind == "choice" and self.default not in [v for v, _ in self.choices]:
            raise ValueError(f"Param {self.name}: default is not one of the choices")


@dataclass(frozen=True)
class Input:
    """One input of a job, named by its role.

    Attributes
    ----------
    role : str
        ``image`` (the layer the filter runs on), ``scribbles`` (the layer named
        ``scribbles``), ``region`` (the selection, as a mask over the image layer),
        ``paths`` (named paths: control lines by role).
    required : bool
        Whether the job fails without it (a missing optional input is ``None``).
    path_roles : tuple of str
        For ``paths``: the path roles read (``source``, ``terminal``, ``mesh``).
    required_paths : tuple of str
        For ``paths``: the roles that must have at least one path.
    help : str
        What the user must provide, for messages and documentation.
    """

    role: str
    required: bool = True
    path_roles: tuple[str, ...] = ()
    required_paths: tuple[str, ...] = ()
    help: str = ""

    def __post_init__(self) -> None:
        if self.role not in INPUT_ROLES:
            raise ValueError(f"Input: unknown role {self.role!r}")


@dataclass(frozen=True)
class Output:
    """One output: a new layer named ``name`` above the source, or the selection."""

    kind: str
    name: str = ""
    help: str = ""

    def __post_init__(self) -> None:
        if self.kind not in OUTPUT_KINDS:
            raise ValueError(f"Output: unknown kind {self.kind!r}")


@dataclass(frozen=True)
class Job:
    """A method as the hosts see it.

    Attributes
    ----------
    name : str
        Identifier (``water_stains``); GIMP names the procedure ``patina-water-stains``.
    label : str
        Menu label.
    help : str
        A paragraph for the procedure's documentation.
    inputs, params, outputs : tuple
        :class:`Input`, :class:`Param` and :class:`Output` entries, in dialog order.
    """

    name: str
    label: str
    help: str
    inputs: tuple[Input, ...]
    params: tuple[Param, ...] = ()
    outputs: tuple[Output, ...] = ()

    def input(self, role: str) -> Input | None:
        """The input with this role, or None."""
        return next((i for i in self.inputs if i.role == role), None)

    def param(self, name: str) -> Param:
        """The parameter called ``name`` (KeyError if none)."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def defaults(self) -> dict[str, object]:
        """``{name: default}`` of every parameter."""
        return {p.name: p.default for p in self.params}


_SEED = Param("seed", "Random seed", "int", 0, 0, 2**31 - 1,
              help="The same inputs and seed give the same result.")
_IMAGE = Input("image", help="the layer to work on")
_METHODS = (("deepprop", "DeepProp (learned, thesis ch. 6)"),
            ("ip", "Instant Propagation (Li et al. 2010)"))
_METHOD_SEGMENT = Param("method", "Method", "choice", "deepprop", choices=_METHODS,
                        help="How the strokes spread over the image.")
_METHOD = Param("method", "Method", "choice", "deepprop",
                choices=(*_METHODS, ("levin", "Levin et al. 2004 (no learning)")),
                help="How the strokes spread over the image.")
_SCRIBBLES = Input("scribbles", help="a layer named 'scribbles' with one colour of strokes per "
                   "region, painted on transparency")
_REGION = Input("region", required=False,
                help="the selection: the edit is applied inside it only (none: everywhere)")

JOBS: dict[str, Job] = {job.name: job for job in (
    Job(
        "segment", "Segment by Scribbles",
        "Splits the layer into the regions marked by the strokes on the 'scribbles' layer "
        "(edit propagation, thesis chapter 6) and adds a layer coloured like the strokes.",
        inputs=(_IMAGE, _SCRIBBLES),
        params=(
            _METHOD_SEGMENT,
            Param("select_label", "Select region", "int", -1, -1, 255,
                  help="Set the selection to this region (0 = first stroke colour); -1 leaves "
                       "the selection as it is."),
            _SEED,
        ),
        outputs=(Output("layer", "Patina regions", "each pixel in its region's stroke colour"),
                 Output("selection", help="the chosen region, when Select region >= 0")),
    ),
    Job(
        "colorize", "Colorize by Scribbles",
        "Colours a grey layer from a few colour strokes on the 'scribbles' layer.",
        inputs=(_IMAGE, _SCRIBBLES, _REGION),
        params=(_METHOD, _SEED),
        outputs=(Output("layer", "Patina colorized"),),
    ),
    Job(
        "recolor", "Recolor by Scribbles",
        "Gives each region marked on the 'scribbles' layer the hue of its stroke colour, "
        "keeping the photograph's shading.",
        inputs=(_IMAGE, _SCRIBBLES, _REGION),
        params=(_METHOD, _SEED),
        outputs=(Output("layer", "Patina recolored"),),
    ),
    Job(
        "tone", "Tone by Scribbles",
        "Changes the exposure of each region marked on the 'scribbles' layer.",
        inputs=(_IMAGE, _SCRIBBLES, _REGION),
        params=(
            _METHOD,
            Param("exposure", "Exposure per region (EV)", "floats", "1.0, -1.0", -10.0, 10.0,
                  help="One exposure change in stops per stroke colour, in the order the "
                       "colours first appear from the top-left, separated by commas."),
            _SEED,
        ),
        outputs=(Output("layer", "Patina toned"),),
    ),
    Job(
        "water_stains", "Water Stains",
        "Simulates water running down the wall from the paths named 'source...' and "
        "adds the deposits as a layer over the photograph (thesis chapter 3). Paths named "
        "'terminal...' stop the water; a path named 'mesh' (4 corners, or 16 points row by "
        "row) sets the perspective.",
        inputs=(_IMAGE, Input("paths", path_roles=("source", "terminal", "mesh"),
                              required_paths=("source",),
                              help="paths named 'source...' where the water starts")),
        params=(
            Param("water_amount", "Water amount", "float", 600.0, 1.0, 10000.0,
                  help="Particles per source-line length equal to the image's longer side."),
            Param("particle_size", "Particle size (%)", "float", 0.5, 0.05, 5.0,
                  help="Particle diameter in percent of the image's longer side."),
            Param("absorptivity", "Absorptivity", "float", 0.2, 0.0, 1.0,
                  help="How fast the wall soaks up the water: larger values give shorter "
                       "streaks."),
            Param("roughness", "Surface roughness", "float", 5.0, 0.0, 10.0,
                  help="How much cracks and joints of the photograph slow and scatter the "
                       "water."),
            Param("deposition_amount", "Deposition amount", "float", 0.15, 0.0, 1.0,
                  help="How much deposit the water lays down: larger values give thicker "
                       "stains."),
            Param("resolvability", "Deposition resolvability", "float", 0.3, 0.0, 1.0,
                  help="How easily deposits dissolve again: larger values blur the stain "
                       "downwards."),
            Param("color", "Stain colour", "color", [75 / 255, 63 / 255, 48 / 255],
                  help="Colour of the deposits (default: dirty-water brown #4b3f30)."),
            _SEED,
        ),
        outputs=(Output("layer", "Patina water stains", "the deposits on transparency"),),
    ),
)}


def get_job(name: str) -> Job:
    """The job called ``name`` (``water_stains`` or ``water-stains``).

    Raises
    ------
    KeyError
        No such job; the message lists the known ones.
    """
    key = name.replace("-", "_")
    if key not in JOBS:
        raise KeyError(f"no Patina job {name!r}; known: {', '.join(JOBS)}")
    return JOBS[key]

