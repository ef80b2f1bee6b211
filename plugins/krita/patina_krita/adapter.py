"""Moving pixels, vector shapes and the selection between a Krita document and ``patina.hosts``.

Everything here works on the document it is given and never on the user's
interface, so :func:`run` serves scripts and the docker alike. The core runs in
Krita's own Python when that can import it (Linux distribution builds use the
system Python); otherwise (official builds ship no numpy) the job goes through
``python -m patina.hosts.server`` to the Python named in ``patina-config.json`` next
to this file, written by ``patina install-plugin krita``, which also copies
the standard-library part of ``patina.hosts`` here as ``patina_hosts``.

Bridge mode keeps one ``python -m patina.hosts.server --serve`` process for Krita's
session (``patina.hosts.bridge``), which also reads the vector shapes' SVG for
the jobs with paths, and in-process mode keeps the jobs' sessions
in Krita's own Python, so a job run again on the same layer (segmenting after
one more stroke) reuses what the last run learned. Files a job keeps with the
image are document annotations named ``patina-<name>``, saved in the .kra.

Pixels: Krita stores U8 and U16 RGBA as B, G, R, A and F16 and F32 as R, G, B,
A. U8, U16 and F32 layers with an sRGB-curve profile are read as they are
(integers scaled to [0, 1] by the core); every other RGBA layer (F16, linear
or other profiles) is converted by Krita's colour management to F32 sRGB in a
scratch document first. New layers are filled in a scratch document at F32
sRGB, converted there to the document's colour space, then copied into a
fresh node which is inserted with one ``addChildNode``: one undo step.
"""

from __future__ import annotations

import os
import sys
from array import array

from krita import Krita, Selection

__all__ = ["BY_NAME", "KritaHost", "apply", "choice_items", "chosen_item", "glance", "hosts",
           "inputs_fingerprint", "mode", "named_key", "prepare", "preview", "read_rgba", "run",
           "svg_strokes", "target_node", "to_document_space"]

HERE = os.path.dirname(os.path.abspath(__file__))
#: The colour space the core works in: sRGB-encoded float.
CORE_SPACE = ("RGBA", "F32", "sRGB-elle-V2-srgbtrc.icc")
#: Profiles whose curve is the sRGB one: their pixels go to the core as stored.
SRGB_PROFILES = ("sRGB-elle-V2-srgbtrc.icc", "sRGB built-in")
#: Storage per depth: (raster dtype, bytes per channel, stored as BGRA).
DEPTHS = {"U8": ("|u1", 1, True), "U16": ("<u2", 2, True), "F16": (None, 2, False),
          "F32": ("<f4", 4, False)}
#: The namespaces of Krita's shape SVG (``sodipodi:nodetypes`` and the like).
SVG_NAMESPACES = ('xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
                  'xmlns:krita="http://krita.org/namespaces/svg/krita" '
                  'xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" '
                  'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"')
#: A job's file output is the document annotation of this prefix + the file's name.
ANNOTATION_PREFIX = "patina-"
MASK_TYPES = ("transparencymask", "filtermask", "transformmask", "selectionmask",
              "colorizemask")


def _load_hosts():
    """patina.hosts and its in-process runner, or the copy here and None (bridge mode)."""
    try:
        import patina.hosts as hosts
        from patina.hosts.run import run_job
        return hosts, run_job
    except Exception:
        for name in [m for m in sys.modules if m == "patina" or m.startswith("patina.")]:
            del sys.modules[name]
        from . import patina_hosts as hosts
        return hosts, None


hosts, run_job = _load_hosts()


def mode() -> str:
    """``in-process`` when Krita's Python runs the core itself, else ``bridge``."""
    return "in-process" if run_job is not None else "bridge"


# --------------------------------------------------------------------------
# Pixels


def _swap_red_blue(data: bytes, item: int) -> bytes:
    """BGRA <-> RGBA of 4-channel pixels with ``item``-byte channels (1 or 2)."""
    out = bytearray(data)
    src = memoryview(data).cast("B" if item == 1 else "H")
    dst = memoryview(out).cast("B" if item == 1 else "H")
    dst[0::4], dst[2::4] = src[2::4], src[0::4]
    return bytes(out)


def _space(node) -> tuple[str, str, str]:
    return node.colorModel(), node.colorDepth(), node.colorProfile()


def _convert(data: bytes, width: int, height: int, source, target) -> bytes:
    """``width`` x ``height`` pixels from colour space ``source`` to ``target``.

    Done by Krita's colour management in a scratch document: converting a node
    of the user's document, even one not in its layer stack, would add an undo step.
    """
    model, depth, profile = source
    scratch = Krita.instance().createDocument(width, height, "patina scratch", model, depth,
                                              profile, 72.0)
    try:
        node = scratch.createNode("pixels", "paintlayer")
        node.setPixelData(data, 0, 0, width, height)
        scratch.rootNode().addChildNode(node, None)
        scratch.waitForDone()
        if not scratch.setColorSpace(*target):
            raise hosts.JobError(f"Krita cannot convert {' '.join(source)} to {' '.join(target)}")
        scratch.waitForDone()
        return bytes(node.pixelData(0, 0, width, height))
    finally:
        scratch.close()


def _pixels(node, rect) -> bytes:
    """The node's pixels in ``rect`` (its projection when it has no paint device)."""
    data = bytes(node.pixelData(*rect)) if node.type() == "paintlayer" else b""
    return data or bytes(node.projectionPixelData(*rect))


def read_rgba(document, node, rect=None) -> hosts.Raster:
    """The node's pixels in ``rect`` (x, y, w, h; default: the canvas) as an RGBA raster in
    the core's encoding.

    Raises
    ------
    JobError
        The node is not RGB (grey, CMYK, Lab, ...): the message says how to convert.
    """
    model, depth, profile = _space(node)
    if model != "RGBA":
        raise hosts.JobError(
            f"Patina works on RGB layers; '{node.name()}' is {model} {depth}. Convert it with "
            "Image > Convert Image Color Space (RGB/Alpha) or Layer > Convert > Convert Layer "
            "Color Space.")
    rect = rect or (0, 0, document.width(), document.height())
    w, h = rect[2], rect[3]
    data = _pixels(node, rect)
    dtype, item, bgra = DEPTHS.get(depth, (None, 0, False))
    if dtype is not None and profile in SRGB_PROFILES:
        return hosts.Raster(_swap_red_blue(data, item) if bgra else data, h, w, 4, dtype)
    return hosts.Raster(_convert(data, w, h, (model, depth, profile), CORE_SPACE), h, w, 4)


def to_document_space(document, raster: hosts.Raster) -> bytes:
    """An RGBA float32 raster (the core's encoding) as bytes in ``document``'s colour space."""
    space = (document.colorModel(), document.colorDepth(), document.colorProfile())
    if space == CORE_SPACE:
        return raster.data
    return _convert(raster.data, raster.width, raster.height, CORE_SPACE, space)


def _mask_bytes(raster: hosts.Raster) -> bytes:
    """A one-channel float32 raster in [0, 1] as selection bytes 0..255."""
    values = array("f")
    values.frombytes(raster.data)
    if sys.byteorder != "little":
        values.byteswap()
    return bytes(min(255, max(0, int(v * 255 + 0.5))) for v in values)


# --------------------------------------------------------------------------
# Vector shapes


def _svg_matrix(transform) -> str:
    values = (transform.m11(), transform.m12(), transform.m21(), transform.m22(),
              transform.dx(), transform.dy())
    return "matrix(" + " ".join(repr(float(v)) for v in values) + ")"


def _shape_svg(document, shape) -> str:
    """One shape as an SVG document whose user units are the canvas's pixels.

    ``shape.toSvg()`` carries the shape's own transform; the parents' part of
    its absolute transform (groups, the layer's offset) wraps it, and points
    (1/72 inch, Krita's shape unit) become pixels at the document's resolution.
    """
    own, absolute = shape.transformation(), shape.absoluteTransformation()
    inverse, invertible = own.inverted()
    parents = inverse * absolute if invertible else absolute
    sx, sy = document.xRes() / 72.0, document.yRes() / 72.0
    return (f"<svg {SVG_NAMESPACES}>"
            f'<g transform="scale({sx!r} {sy!r})"><g transform="{_svg_matrix(parents)}">'
            f"{shape.toSvg()}</g></g></svg>")


#: Shapes whose SVG is path data (``<path>``, groups of them): what the core's reader takes.
PATH_SHAPES = ("KoPathShape", "groupshape")


def _nodes(node):
    """Every node below ``node``, depth first, bottom first."""
    for child in node.childNodes():
        yield child
        yield from _nodes(child)


def _path_shapes(layer):
    """(name, shape) of each path shape on a vector layer.

    A shape goes by its own name when that names a path role (``source 2``),
    else by its layer's (a vector layer ``terminal`` holding several lines, a
    layer ``weathering`` holding a two-point path): roles pick what they need.
    """
    for shape in layer.shapes():
        if shape.type() in PATH_SHAPES:
            yield (shape.name() if hosts.path_role(shape.name()) else layer.name()), shape


def _vector_shapes(document):
    """(name, shape) of every path shape on every vector layer, bottom first."""
    for node in _nodes(document.rootNode()):
        if node.type() == "vectorlayer":
            yield from _path_shapes(node)


def svg_strokes(svgs: list[str]) -> list[list[tuple[list, list, bool]]]:
    """Per SVG text, its strokes as (polyline, anchors, closed), through the core's reader.

    In bridge mode the session's kept bridge process reads them, the one that runs the jobs.
    """
    if run_job is not None:
        from patina.hosts.run import svg_strokes as read

        return read(svgs)
    return _bridge().paths(svgs)


def prepare() -> None:
    """Start loading the methods before the first run (the Patina menu's entries call it):
    in bridge mode the kept bridge process starts, and loads them itself; in-process, a
    thread here loads them, once per Krita session."""
    if run_job is None:
        try:
            _bridge().start()
        except hosts.JobError:
            pass  # run() meets the same error and reports it as the job's
    elif not _WARM_UP:
        from patina.hosts.run import warm_in_background

        _WARM_UP.append(warm_in_background())


_WARM_UP: list = []  # the in-process warm-up's thread, once started


def _bridge():
    """The kept ``python -m patina.hosts.server --serve`` of the Python the config names."""
    config = hosts.read_config(HERE)
    return hosts.bridge(config["python"], config.get("version", ""))


class KritaHost:
    """The ``patina.hosts.Host`` of one Krita document and the layer the job runs on.

    Every raster covers the canvas (0, 0, width, height): Krita's layers share
    the document's coordinates, whatever their offsets.
    """

    #: Krita's words for a named path (a shape on a vector layer, either named).
    path_words = "draw {what} on a vector layer named '{name}'"

    def __init__(self, document, node):
        self.document, self.node = document, node
        self.width, self.height = document.width(), document.height()
        self._paths = None

    def image(self) -> hosts.Raster:
        return read_rgba(self.document, self.node)

    def layer(self, name: str, item=None) -> hosts.Raster | None:
        found = [item] if item is not None else _named(self.document, name)
        if not found:
            return None
        if found[0].uniqueId() == self.node.uniqueId():
            raise hosts.JobError(f"Run Patina on the photograph's layer, not on "
                                 f"'{self.node.name()}'.")
        return read_rgba(self.document, found[0])

    def layers(self, prefix: str, item=None):
        """Each layer named ``prefix...`` but the image's, bottom first, over its own bounds
        (the chosen layer ``item`` only, when given)."""
        placed = []
        for node in [item] if item is not None else _nodes(self.document.rootNode()):
            if item is None and (node.type() in MASK_TYPES or node.type() == "grouplayer"
                                 or node.uniqueId() == self.node.uniqueId()
                                 or not hosts.is_named(node.name(), prefix)):
                continue
            bounds = node.bounds()
            if bounds.width() <= 0 or bounds.height() <= 0:
                continue  # an empty layer: nothing to place
            rect = (bounds.x(), bounds.y(), bounds.width(), bounds.height())
            placed.append((node.name(), read_rgba(self.document, node, rect), rect[:2]))
        return placed

    def file(self, name: str) -> bytes | None:
        key = ANNOTATION_PREFIX + name
        if key not in self.document.annotationTypes():
            return None
        return bytes(self.document.annotation(key))

    def region(self) -> hosts.Raster | None:
        selection = self.document.selection()
        if selection is None:
            return None
        data = bytes(selection.pixelData(0, 0, self.width, self.height))
        return hosts.Raster(data, self.height, self.width, 1, "|u1")

    def paths(self, item=None):
        """Every path stroke, read once per job (each path role asks for them); with
        ``item``, a vector layer or a shape chosen, only its strokes."""
        if item is not None:
            chosen = (_path_shapes(item) if item.type() == "vectorlayer"
                      else [(item.name(), item)])
            return self._strokes(list(chosen))
        if self._paths is None:
            self._paths = self._strokes([(name, shape) for name, shape
                                         in _vector_shapes(self.document) if name.strip()])
        return self._paths

    def _strokes(self, named):
        """(name, polyline, anchors, closed) of each stroke of the ``(name, shape)`` pairs."""
        strokes = svg_strokes([_shape_svg(self.document, shape) for _, shape in named]) \
            if named else []
        return [(name, line, anchors, closed)
                for (name, _), shape_strokes in zip(named, strokes, strict=True)
                for line, anchors, closed in shape_strokes]

    def unusable(self, item) -> str:
        # a layer (a node) chosen; shapes have no id and are never the layer the job runs on
        if hasattr(item, "uniqueId") and item.uniqueId() == self.node.uniqueId():
            return "the layer the job runs on"
        return ""


def _named(document, name: str) -> list:
    """The layers (not masks) called ``name``, case and surrounding spaces ignored."""
    return [n for n in _nodes(document.rootNode()) if n.name().strip().lower() == name.lower()
            and n.type() not in MASK_TYPES]


# --------------------------------------------------------------------------
# Layers and paths chosen in the docker

#: The key of "(by name)" in a docker's combo box: nothing chosen, the role's name rule.
BY_NAME = ""


def choice_items(document, choice) -> list[tuple[str, str]]:
    """What the docker offers for ``choice`` (a ``hosts.Choice``): (label, key) of each paint
    layer, or of each vector layer and each path shape on one (``layer / shape``), bottom
    first; the keys are what :func:`chosen_item` finds the item by."""
    items = []
    for node in _nodes(document.rootNode()):
        key = node.uniqueId().toString()
        if choice.kind == "layer" and node.type() == "paintlayer":
            items.append((node.name(), key))
        elif choice.kind == "path" and node.type() == "vectorlayer":
            items.append((node.name(), key))
            items += [(f"{node.name()} / {shape.name()}", f"{key}/{i}")
                      for i, shape in enumerate(node.shapes()) if shape.type() in PATH_SHAPES]
    return items


def named_key(document, choice) -> str:
    """The key of the item ``choice`` reads by name, for the docker to show chosen, or
    :data:`BY_NAME` where there is none or by name reads several (``source...``)."""
    if not choice.named:
        return BY_NAME
    kinds = ("paintlayer",) if choice.kind == "layer" else ("vectorlayer",)
    found = [n for n in _named(document, choice.named) if n.type() in kinds]
    return found[0].uniqueId().toString() if found else BY_NAME


def chosen_item(document, key: str):
    """The layer or shape of a :func:`choice_items` key in ``document``; None for
    :data:`BY_NAME` or an item no longer there."""
    layer_key, _, index = key.partition("/")
    node = next((n for n in _nodes(document.rootNode())
                 if key and n.uniqueId().toString() == layer_key), None)
    if node is None or not index:
        return node
    shapes = node.shapes()
    return shapes[int(index)] if int(index) < len(shapes) else None


# --------------------------------------------------------------------------
# Results


def apply(document, node, job, result) -> list:
    """Add the result's layers above ``node``, set the selection and keep the files with the
    document; return the new layers (bottom first).

    Each layer is filled (converted to the document's colour space) and given its
    output's blend mode and opacity before it is inserted, so inserting it is one
    undo step and the source is untouched. Several layers go into a group layer
    named after the job, filled before it is inserted: one undo step too. Krita
    composites every layer in the document's colour space: an output's
    ``perceptual`` space is what an sRGB document does; a linear-light document
    blends in linear light.
    """
    layers = []
    for name, raster in result.layers:
        output = job.output(name)
        new = document.createNode(name, "paintlayer")
        new.setPixelData(to_document_space(document, raster), 0, 0, document.width(),
                         document.height())
        new.setBlendingMode(output.blend)  # Krita's composite ops: "normal", "multiply"
        new.setOpacity(round(255 * output.opacity))
        layers.append(new)
    top = None
    if len(layers) == 1:
        top = layers[0]
    elif layers:
        top = document.createGroupLayer(f"Patina {job.label}")
        top.setChildNodes(layers)  # a group outside the document: not an undo step
    try:
        if top is not None:
            node.parentNode().addChildNode(top, node)
            document.waitForDone()
        if result.selection is not None:
            selection = Selection()
            selection.setPixelData(_mask_bytes(result.selection), 0, 0, document.width(),
                                   document.height())
            document.setSelection(selection)
        for name, data in result.files.items():
            document.setAnnotation(ANNOTATION_PREFIX + name, f"Patina {job.label}: {name}",
                                   bytes(data))  # PyQt passes bytes as a QByteArray
    except Exception:
        if top is not None and top.parentNode() is not None:
            top.remove()
        raise
    document.refreshProjection()
    return layers


def target_node(document, node=None):
    """The layer a job runs on: ``node``, else the document's active layer.

    Raises
    ------
    JobError
        No document, or the node is a mask.
    """
    if document is None:
        raise hosts.JobError("Patina: open an image first.")
    node = node or document.activeNode()
    if node is None or node.type() in MASK_TYPES or node.parentNode() is None:
        raise hosts.JobError("Patina works on a layer: select the photograph's layer.")
    return node


def run(method: str, document=None, /, *, node=None, progress=None, **params) -> list:
    """Run the job ``method`` on a document without dialogs; return the new layers.

    Parameters
    ----------
    method : str
        A job name of ``patina.hosts.JOBS`` (``segment``, ``water_stains`` or
        ``water-stains``, ...).
    document : krita.Document, optional
        Default: the active document.
    node : krita.Node, optional
        The layer to work on. Default: the document's active layer.
    progress : callable, optional
        ``progress(fraction, message)``; raising ``patina.hosts.JobCancelled`` stops the job.
    **params
        The job's parameters by name (defaults for the rest), and the layers (nodes) and
        paths (vector layers or shapes) chosen for its inputs, by ``hosts.choices`` name
        (``scribbles_layer=node``; None or absent: the one named as before).

    Returns
    -------
    list of krita.Node
        The new layers, already in the document (bottom first).

    Raises
    ------
    JobError
        Bad inputs or parameters (the message is for the user); the document is unchanged.
    JobCancelled
        ``progress`` cancelled the job; the document is unchanged.
    """
    job, document, node, request = _request(method, document, node, params)
    return apply(document, node, job, _run(request, progress))


def preview(method: str, document=None, /, *, node=None, side: int = 256, **params):
    """The job's result over the layer, at most ``side`` pixels wide and high, as the docker's
    preview pane shows it (``patina.hosts.Request.preview``); the document is not touched.

    Takes ``run``'s arguments; returns an 8-bit RGB ``patina.hosts.Raster`` and the
    :func:`inputs_fingerprint` of what it read (read once, for both).

    Raises
    ------
    JobError
        Bad inputs or parameters, or a job without a preview (its message).
    """
    _, _, _, request = _request(method, document, node, params)
    digest = request.inputs_digest()
    request.preview = side
    return _run(request, None).layers[0][1], digest


def inputs_fingerprint(method: str, document=None, /, *, node=None, **params) -> str:
    """A digest of what the job reads from the document besides its parameters: the layers'
    pixels and places, the paths (or the message of what is missing). The docker previews
    again when it changes: when the user paints on the brush layer, moves an object layer
    or edits a source line on the canvas.

    Takes ``run``'s arguments.
    """
    try:
        request = _request(method, document, node, params)[3]
    except hosts.JobError as err:
        return f"missing: {err}"
    return request.inputs_digest()


def glance(document, side: int = 32) -> tuple:
    """A quick look at ``document``: each layer's id, place and small thumbnail, each vector
    shape's SVG. The docker reads the job's inputs again (:func:`inputs_fingerprint`) when
    it changes: reading them takes a large image's time, a glance a few milliseconds."""
    seen = []
    for node in _nodes(document.rootNode()):
        box = node.bounds()
        thumb = node.thumbnail(side, side)
        bits = thumb.constBits()
        bits.setsize(thumb.sizeInBytes())
        shapes = tuple(shape.toSvg() for shape in node.shapes()) \
            if node.type() == "vectorlayer" else ()
        seen.append((node.uniqueId().toString(), node.name(), box.x(), box.y(), box.width(),
                     box.height(), bytes(bits), shapes))
    return tuple(seen)


def _request(method, document, node, params):
    """(job, document, node, request) of ``run``'s arguments; ``params`` keeps the job's
    parameters (the chosen layers and paths are taken out)."""
    try:
        job = hosts.get_job(method)
    except KeyError as err:
        raise hosts.JobError(str(err.args[0])) from None
    document = document or Krita.instance().activeDocument()
    node = target_node(document, node)
    names = {c.name for c in hosts.choices(job)}
    chosen = {name: params.pop(name) for name in names & set(params)}
    request = hosts.collect(job, KritaHost(document, node), params, chosen=chosen,
                            document=session_key(document, node))
    return job, document, node, request


def _run(request, progress):
    """The request's result, in Krita's Python or the kept bridge."""
    return run_job(request, progress) if run_job is not None else _bridge().run(request,
                                                                                progress)


def session_key(document, node) -> str:
    """What names a document's layer across runs (its jobs' sessions): their unique ids."""
    return f"krita-{document.rootNode().uniqueId().toString()}-{node.uniqueId().toString()}"
