"""Cases run inside GIMP (``gimp-console-3.0 --batch-interpreter=python-fu-eval``).

Each case builds an image from a bundled sample, runs one Patina procedure
through the PDB as a script would, and records what a test asserts: the
procedure's status and message, the new layers (name, place, size, offsets)
and their largest difference from what the core gives on the same inputs
(computed here, in GIMP's Python, with the core from the checkout), whether
the source layer's stored bytes and the rest of the image are unchanged.
``main`` writes one JSON report; ``test_gimp.py`` reads it.

Differences are measured in the image's own encoding (linear light for linear
precisions) against the storage's step: 1/255 at 8 bits, 1/65535 at 16, and
half-float, float32 rounding for the float precisions.
"""

import itertools
import json
import struct
import sys
import time
import traceback

import gi

gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
gi.require_version("Babl", "0.1")
gi.require_version("Gio", "2.0")
from gi.repository import Babl, Gegl, Gimp, Gio, GLib  # noqa: E402

sys.path.insert(0, "/opt/patina/core")  # the reference: the core itself, in this Python
import cv2  # noqa: E402
import numpy as np  # noqa: E402
from session_scene import BLUE, GREEN, RED, paint, sample_pixels, session_strokes  # noqa: E402

import patina  # noqa: E402
from patina.cli import main as patina_cli  # noqa: E402
from patina.hosts import JOBS  # noqa: E402
from patina.image import linear_to_srgb, load, save, srgb_to_linear  # noqa: E402
from patina.samples import load_sample  # noqa: E402

P = Gimp.Precision
PRECISIONS = {name: getattr(P, name) for name in (
    "U8_NON_LINEAR", "U8_LINEAR", "U8_PERCEPTUAL", "U16_NON_LINEAR", "U16_LINEAR",
    "U16_PERCEPTUAL", "U32_NON_LINEAR", "U32_LINEAR", "U32_PERCEPTUAL", "HALF_NON_LINEAR",
    "HALF_LINEAR", "HALF_PERCEPTUAL", "FLOAT_NON_LINEAR", "FLOAT_LINEAR", "FLOAT_PERCEPTUAL",
    "DOUBLE_NON_LINEAR", "DOUBLE_LINEAR", "DOUBLE_PERCEPTUAL")}
STEP = {"U8": 1 / 255, "U16": 1 / 65535, "U32": 2e-6, "HALF": 1e-3, "FLOAT": 2e-6,
        "DOUBLE": 2e-6}
FORMATS = {1: "Y float", 3: "R'G'B' float", 4: "R'G'B'A float"}  # as the plug-in reads
SEED = 3
# GIMP 3.0 gives PDB callers black for an unset colour argument (its own foggify too), so
# scripts pass the colour: here the job's default.
STAIN = JOBS["water_stains"].param("color").default


def read(drawable, x=0, y=0, w=None, h=None, channels=None):
    w = drawable.get_width() if w is None else w
    h = drawable.get_height() if h is None else h
    channels = channels or (4 if drawable.has_alpha() else 3)
    data = drawable.get_buffer().get(Gegl.Rectangle.new(x, y, w, h), 1.0, FORMATS[channels],
                                     Gegl.AbyssPolicy.NONE)
    return np.frombuffer(bytes(data), np.float32).reshape(h, w, channels).copy()


def raw(drawable):
    """The drawable's stored bytes, in its own format."""
    w, h = drawable.get_width(), drawable.get_height()
    return bytes(drawable.get_buffer().get(Gegl.Rectangle.new(0, 0, w, h), 1.0, None,
                                           Gegl.AbyssPolicy.NONE))


def write(drawable, array, x=0, y=0):
    h, w, c = array.shape
    buffer = drawable.get_buffer()
    buffer.set(Gegl.Rectangle.new(x, y, w, h), FORMATS[c],
               np.ascontiguousarray(array, np.float32).tobytes())
    buffer.flush()
    drawable.update(x, y, w, h)


def make_image(sample, size, canvas, offset, precision="U8_NON_LINEAR", alpha=False):
    """A canvas-sized RGB image with a ``photo`` layer of ``size`` from a sample at ``offset``."""
    w, h = size
    pixels = sample_pixels(sample, size)
    if alpha:
        ramp = np.linspace(0.4, 1.0, w, dtype=np.float32)[None, :, None]
        pixels = np.concatenate([pixels, np.broadcast_to(ramp, (h, w, 1))], axis=2)
    image = Gimp.Image.new(*canvas, Gimp.ImageBaseType.RGB)
    kind = Gimp.ImageType.RGBA_IMAGE if alpha else Gimp.ImageType.RGB_IMAGE
    layer = Gimp.Layer.new(image, "photo", w, h, kind, 100.0, Gimp.LayerMode.NORMAL)
    image.insert_layer(layer, None, 0)
    layer.set_offsets(*offset)
    write(layer, pixels)
    if precision != "U8_NON_LINEAR":
        image.convert_precision(PRECISIONS[precision])
        layer = image.get_layers()[0]
    return image, layer


def add_scribbles(image, strokes, offset=(0, 0), size=None):
    """A ``scribbles`` layer (RGBA) with rectangles ``(x, y, w, h, colour)`` in image pixels."""
    w, h = size or (image.get_width(), image.get_height())
    layer = Gimp.Layer.new(image, "scribbles", w, h, Gimp.ImageType.RGBA_IMAGE, 100.0,
                           Gimp.LayerMode.NORMAL)
    image.insert_layer(layer, None, 0)
    layer.set_offsets(*offset)
    pixels = np.zeros((h, w, 4), np.float32)
    for x, y, sw, sh, color in strokes:
        pixels[y - offset[1]:y - offset[1] + sh, x - offset[0]:x - offset[0] + sw] = (*color, 1)
    write(layer, pixels)
    return layer


def scribbles_over(image, layer, name="scribbles"):
    """The strokes of the layer ``name`` as the core sees them: RGBA over the photo layer
    (transparent outside)."""
    strokes = next(la for la in image.get_layers() if la.get_name() == name)
    _, sx, sy = strokes.get_offsets()
    _, lx, ly = layer.get_offsets()
    return read(strokes, lx - sx, ly - sy, layer.get_width(), layer.get_height(), 4)


def add_path(image, name, points):
    path = Gimp.Path.new(image, name)
    image.insert_path(path, None, 0)
    stroke = path.bezier_stroke_new_moveto(*points[0])
    for point in points[1:]:
        path.bezier_stroke_lineto(stroke, *point)
    return path


def polyline_of(path, layer, drawn):
    """The path's polyline in layer pixels, as GIMP interpolates it (checked against ``drawn``)."""
    _, lx, ly = layer.get_offsets()
    coords, _ = path.stroke_interpolate(path.get_strokes()[0], 0.2)
    line = np.array(coords, np.float64).reshape(-1, 2)
    # every interpolated point lies on the drawn polyline; the ends are its ends
    ends = np.array(drawn, float)

    def distance(p):  # to the nearest segment of the drawn polyline
        return min(np.linalg.norm(p - (s + np.clip(np.dot(p - s, e - s) / np.dot(e - s, e - s),
                                                   0, 1) * (e - s)))
                   for s, e in itertools.pairwise(ends))

    dist = [distance(p) for p in line]
    assert max(dist) < 1e-6 and np.allclose(line[0], drawn[0]) and np.allclose(line[-1], drawn[-1])
    return line - (lx, ly)


def rect_mask(layer, rect):
    """1 inside the image-space rectangle ``(x, y, w, h)``, over the layer."""
    _, lx, ly = layer.get_offsets()
    mask = np.zeros((layer.get_height(), layer.get_width()), np.float32)
    x, y, w, h = rect
    mask[max(0, y - ly):max(0, y - ly + h), max(0, x - lx):max(0, x - lx + w)] = 1
    return mask


def fresh_rng():
    """Reset OpenCV's global RNG to a new process's state, which the plug-in runs with.

    The core's GrabCut refinement draws from that RNG without seeding it, so in this
    (python-fu-eval) process a segmentation after an earlier one differed from the
    plug-in's (labels flipped, up to 0.8 apart) although both are seeded.
    """
    cv2.setRNGSeed(0)


def blend(result, source, mask):
    m = mask[:, :, None]
    color = (1 - m) * source[:, :, :3] + m * result[:, :, :3]
    return np.concatenate([color, result[:, :, 3:]], axis=2)


def state(image):
    """What must not change on a failed call: layers, their bytes, paths, the selection."""
    return {"layers": [(la.get_name(), raw(la)) for la in image.get_layers()],
            "paths": [p.get_name() for p in image.get_paths()],
            "channels": len(image.get_channels()),
            "selection": raw(image.get_selection())}


def layer_ids(image):
    """The ids of the image's layers, top first (no pixels read)."""
    return [la.get_id() for la in image.get_layers()]


def restored(image, ids, before, read=state):
    """Whether ``image`` is back to ``before`` (what ``read`` gave) with layers ``ids``, asked
    while an undo may be running.

    Pixels are read only once the layers are ``ids`` again: a layer that the undo takes away
    between listing the layers and reading them is invalid for a plug-in (its buffer is
    None), which would end the batch code before it reports.
    """
    return layer_ids(image) == ids and read(image) == before


def color(rgb):
    """A Gegl.Color from sRGB-encoded RGB in [0, 1]."""
    value = Gegl.Color.new("black")
    value.set_bytes(Babl.format("R'G'B' double"), GLib.Bytes.new(struct.pack("=3d", *rgb)))
    return value


def run(name, image, layer, **params):
    """Call the procedure as a script would; (status nick, message, seconds)."""
    procedure = Gimp.get_pdb().lookup_procedure(name)
    if procedure is None:
        return "missing", f"{name} is not registered", 0.0
    config = procedure.create_config()
    config.set_property("run-mode", Gimp.RunMode.NONINTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    for key, value in params.items():
        if key == "color":
            value = color(value)
        config.set_property(key.replace("_", "-"), value)
    start = time.perf_counter()
    values = procedure.run(config)
    seconds = time.perf_counter() - start
    status = values.index(0).value_nick
    message = values.index(1) if values.length() > 1 else ""
    return status, message or "", seconds


def difference(got, want, precision):
    """Largest difference of RGBA layers in the storage's encoding (linear for linear precisions).

    Colours are compared premultiplied by alpha: GIMP keeps no colour where alpha is 0.
    """
    def encoded(rgba):
        color = np.clip(rgba[..., :3], 0, 1)
        if precision.split("_", 1)[1] == "LINEAR":
            color = srgb_to_linear(color)
        return np.concatenate([color * rgba[..., 3:], rgba[..., 3:]], axis=2)

    return float(np.max(np.abs(encoded(got) - encoded(want))))


#: Where :func:`keep` saves layers to look at (set by :func:`main`; None: nowhere).
LAYERS_DIR = None


def keep(name, **arrays):
    """Save float arrays as ``LAYERS_DIR/<name>-<key>.npy``, for a person to look at."""
    if LAYERS_DIR is None:
        return
    import os

    os.makedirs(LAYERS_DIR, exist_ok=True)
    stem = "".join(c if c.isalnum() else "_" for c in name)
    for key, array in arrays.items():
        np.save(f"{LAYERS_DIR}/{stem}-{key}.npy", np.asarray(array, np.float32))


def success_case(name, procedure, image, layer, reference, precision="U8_NON_LINEAR",
                 layer_name="", selection=None, **params):
    """Run ``procedure``; compare its new layer with ``reference()`` computed from the source."""
    before = raw(layer)
    source = read(layer)
    count = len(image.get_layers())
    status, message, seconds = run(procedure, image, layer, **params)
    report = {"name": name, "procedure": procedure, "precision": precision, "status": status,
              "message": message, "seconds": round(seconds, 2),
              "tolerance": STEP[precision.split("_")[0]] + 1e-6}
    if status != "success":
        return report
    layers = image.get_layers()
    position = layers.index(layer)
    new = layers[position - 1] if position else None
    fresh_rng()
    want, want_selection = reference(source)
    want = with_alpha(want[..., :3], want if want.shape[2] == 4 else source)
    _, nx, ny = new.get_offsets()
    keep(name, source=source, result=read(new, channels=4), core=want)
    report.update(
        layers_added=len(layers) - count, new_layer=new.get_name(), expected_name=layer_name,
        above_source=position >= 1, same_parent=new.get_parent() == layer.get_parent(),
        offsets_match=(nx, ny) == tuple(layer.get_offsets()[1:]),
        size_match=(new.get_width(), new.get_height()) == (layer.get_width(), layer.get_height()),
        source_unchanged=raw(layer) == before,
        source_selected=list(image.get_selected_layers()) == [layer],
        max_difference=difference(read(new, channels=4), want, precision),
        alpha_range=[float(want[..., 3].min()), float(want[..., 3].max())])
    if selection is not None:
        _, lx, ly = layer.get_offsets()
        got = read(image.get_selection(), lx, ly, layer.get_width(), layer.get_height(), 1)
        report["selection_difference"] = float(np.max(np.abs(got[..., 0] - want_selection)))
        outside = read(image.get_selection(), 0, 0, image.get_width(), image.get_height(), 1)
        outside[ly:ly + layer.get_height(), lx:lx + layer.get_width()] = 0
        report["selection_outside"] = float(outside.max())
    return report


def failure_case(name, procedure, image, layer, expect, **params):
    """Run ``procedure`` on bad input: it must fail with a message and change nothing."""
    before = state(image)
    status, message, _ = run(procedure, image, layer, **params)
    return {"name": name, "procedure": procedure, "status": status, "message": message,
            "expect": expect, "unchanged": state(image) == before}


def with_alpha(rgb, source):
    """``rgb`` with the alpha of ``source`` (opaque if it has none)."""
    alpha = source[..., 3:] if source.shape[2] == 4 else np.ones((*rgb.shape[:2], 1), np.float32)
    return np.concatenate([rgb, alpha], axis=2)


# --------------------------------------------------------------------------
# The cases


def stains_image(precision, offset=(5, 3), canvas=(60, 40), alpha=False):
    image, layer = make_image("cement_blocks", (48, 32), canvas, offset, precision, alpha)
    ox, oy = offset
    source = [(ox + 4, oy + 3), (ox + 40, oy + 3)]
    terminal = [(ox, oy + 27), (ox + 47, oy + 27)]
    paths = add_path(image, "source 1", source), add_path(image, "terminal", terminal)
    return image, layer, paths, (source, terminal)


def stains_reference(layer, paths, drawn, mesh=None):
    sources = [polyline_of(paths[0], layer, drawn[0])]
    terminals = [polyline_of(paths[1], layer, drawn[1])]

    def reference(source):
        result = patina.water_stains(source, sources, terminals, mesh=mesh, water_amount=80.0,
                                     seed=SEED, color=STAIN)
        return result.layer, None
    return reference


def flattened(image, layer, keep):
    """The image's own rendering of ``layer`` and the layers in ``keep`` (others hidden), flattened,
    over ``layer``'s area, read as the plug-in reads (sRGB-encoded float)."""
    copy = image.duplicate()
    names = {la.get_name() for la in keep} | {layer.get_name()}
    for la in copy.get_layers():
        la.set_visible(la.get_name() in names)
    for la in [la for la in copy.get_layers() if not la.get_visible()]:
        copy.remove_layer(la)
    flat = copy.flatten()
    _, lx, ly = layer.get_offsets()
    _, fx, fy = flat.get_offsets()
    pixels = read(flat, lx - fx, ly - fy, layer.get_width(), layer.get_height(), 3)
    copy.delete()
    return pixels


def cli_stains(source, drawn_lines, folder="/tmp/patina-cli-stains"):
    """``patina stains --out`` on ``source`` (the layer as an 8-bit PNG) and these lines."""
    import os

    os.makedirs(folder, exist_ok=True)
    save(f"{folder}/in.png", source, bits=8)
    (sources, terminals) = drawn_lines
    args = ["stains", f"{folder}/in.png", "--out", f"{folder}/out.png", "--water-amount", "80",
            "--seed", str(SEED), "--quiet"]
    for line in sources:
        args += ["--source", " ".join(f"{float(x)!r},{float(y)!r}" for x, y in line)]
    for line in terminals:
        args += ["--terminal", " ".join(f"{float(x)!r},{float(y)!r}" for x, y in line)]
    if os.path.exists(f"{folder}/out.png"):
        os.remove(f"{folder}/out.png")
    patina_cli(args)
    return load(f"{folder}/out.png")[..., :3]


def flatten_case():
    """The stains layer as GIMP renders it equals ``patina stains --out`` (2/255, 8 bits).

    Generic over the job's declared blend mode and space: the expected image is the
    CLI's own composite, whatever the core's model is.
    """
    image, layer, paths, drawn = stains_image("U8_NON_LINEAR", offset=(0, 0), canvas=(48, 32))
    source = read(layer)
    lines = ([polyline_of(paths[0], layer, drawn[0])], [polyline_of(paths[1], layer, drawn[1])])
    status, message, _ = run("patina-water-stains", image, layer, water_amount=80.0, seed=SEED,
                             color=STAIN)
    report = {"name": "water-stains flattened", "status": status, "message": message}
    if status == "success":
        new = image.get_layers()[0]
        output = JOBS["water_stains"].output(new.get_name())
        want = cli_stains(source, lines)
        got = flattened(image, layer, [new])
        report.update(flatten_difference=float(np.max(np.abs(got - want))),
                      stain_max=float(np.max(np.abs(want - source[..., :3]))),
                      blend=output.blend, space=output.space,
                      layer_mode=new.get_mode().value_nick,
                      composite_space=new.get_composite_space().value_nick)
    return report


def stains_cases(precisions):
    yield flatten_case()
    for precision in precisions:
        image, layer, paths, drawn = stains_image(precision)
        yield success_case(f"water-stains {precision}", "patina-water-stains", image, layer,
                           stains_reference(layer, paths, drawn), precision,
                           "Patina water stains", water_amount=80.0, seed=SEED, color=STAIN)
    image, layer, paths, drawn = stains_image("U16_LINEAR", offset=(-6, 9), alpha=True)
    corners = [(-6 + 2, 11), (-6 + 46, 11), (-6 + 44, 39), (-6 + 4, 39)]
    add_path(image, "mesh", corners)
    mesh = np.array(corners, float) - (-6, 9)
    yield success_case("water-stains mesh, offset outside the canvas, alpha", "patina-water-stains",
                       image, layer, stains_reference(layer, paths, drawn, mesh), "U16_LINEAR",
                       "Patina water stains", water_amount=80.0, seed=SEED, color=STAIN)
    image, layer, paths, drawn = stains_image("U8_NON_LINEAR")
    image.remove_path(paths[0])
    yield failure_case("water-stains without a source path", "patina-water-stains", image,
                       layer, "name it 'source'")
    image, layer, paths, drawn = stains_image("U8_NON_LINEAR")
    add_path(image, "source 2", [(0, 100), (30, 100)])  # below the layer
    yield failure_case("water-stains with a source off the layer", "patina-water-stains",
                       image, layer, "expected a line crossing")


def scribbled_image(precision="U8_NON_LINEAR", offset=(4, 2), alpha=False, gray=False):
    """A 48 x 32 lighthouse layer with three stroke colours on a shifted scribbles layer."""
    image, layer = make_image("lighthouse", (48, 32), (56, 40), offset, precision, alpha)
    ox, oy = offset
    add_scribbles(image, [(ox + 3, oy + 3, 12, 3, RED), (ox + 30, oy + 20, 10, 4, BLUE),
                          (ox + 20, oy + 10, 3, 8, GREEN)], offset=(1, 1), size=(54, 38))
    image.set_selected_layers([layer])
    return image, layer


def propagation_cases():
    image, layer = scribbled_image()
    strokes = scribbles_over(image, layer)

    def segment_reference(method, label=-1):
        def reference(source):
            seg = patina.segment(source[..., :3], strokes, method=method, seed=SEED)
            return with_alpha(seg.label_image(), source), (seg.mask(label) if label >= 0 else None)
        return reference

    yield success_case("segment ip, select region 1", "patina-segment", image, layer,
                       segment_reference("ip", 1), layer_name="Patina regions", selection=True,
                       method="ip", select_label=1, seed=SEED)
    image, layer = scribbled_image(alpha=True)
    yield success_case("segment deepprop, alpha", "patina-segment", image, layer,
                       segment_reference("deepprop"), layer_name="Patina regions",
                       method="deepprop", seed=SEED)
    for precision in ("U8_NON_LINEAR", "U16_LINEAR", "FLOAT_LINEAR"):
        image, layer = scribbled_image(precision)
        strokes = scribbles_over(image, layer)
        yield success_case(f"recolor {precision}", "patina-recolor", image, layer,
                           lambda s, k=strokes: (patina.recolor(s, k, method="ip", seed=SEED),
                                                 None),
                           precision, "Patina recolored", method="ip", seed=SEED)
    image, layer = scribbled_image()
    strokes = scribbles_over(image, layer)
    selected = (10, 6, 30, 20)
    image.select_rectangle(Gimp.ChannelOps.REPLACE, *selected)
    mask = rect_mask(layer, selected)
    yield success_case("tone inside a selection", "patina-tone", image, layer,
                       lambda s: (blend(patina.tone(s, strokes, [1.0, -1.0, 0.5], method="ip",
                                                    seed=SEED), s, mask), None),
                       layer_name="Patina toned", method="ip", exposure="1, -1, 0.5", seed=SEED)
    image, layer = scribbled_image()
    strokes = scribbles_over(image, layer)
    yield success_case("colorize", "patina-colorize", image, layer,
                       lambda s: (with_alpha(patina.colorize(s[..., :3], strokes, method="levin",
                                                             seed=SEED), s), None),
                       layer_name="Patina colorized", method="levin", seed=SEED)
    # bad inputs
    image, layer = make_image("lighthouse", (48, 32), (48, 32), (0, 0))
    yield failure_case("segment without a scribbles layer", "patina-segment", image, layer,
                       "add a layer named 'scribbles'")
    image, layer = scribbled_image()
    image.select_rectangle(Gimp.ChannelOps.REPLACE, 0, 36, 56, 4)  # below the layer
    yield failure_case("recolor with a selection outside the layer", "patina-recolor", image,
                       layer, "selection does not cover any pixel")
    image, layer = scribbled_image()
    yield failure_case("segment selecting a region that does not exist", "patina-segment",
                       image, layer, "expected a region from 0 to 2", select_label=5)
    image, layer = scribbled_image()
    yield failure_case("tone with too few exposures", "patina-tone", image, layer, "exposure",
                       exposure="1")
    image, layer = scribbled_image()
    strokes_layer = next(la for la in image.get_layers() if la.get_name() == "scribbles")
    yield failure_case("filter run on the scribbles layer", "patina-recolor", image,
                       strokes_layer, "not on 'scribbles'")


def region_labels(regions, colors):
    """Each pixel's label from a regions layer (the nearest stroke colour)."""
    distance = np.abs(regions[:, :, None, :3] - np.asarray(colors)[None, None]).sum(axis=3)
    return np.argmin(distance, axis=2)


def session_case(name, size=(96, 64), method="ip", strokes=None, edits=None):
    """Segment, then edit the strokes and segment again, edit by edit: each later run goes on
    from the session of the one before. Each run's regions against a fresh fit on its
    strokes, and the times.

    ``strokes`` are ``(x, y, w, h, colour)`` rectangles; each of ``edits`` paints one such
    rectangle, or erases it where its colour is None (default: two strokes, then one of a
    new colour added and erased again).
    """
    w, h = size
    strokes = strokes or [(4, 4, w // 3, 3, RED), (w // 2, h - 10, w // 3, 4, BLUE)]
    edits = edits or [(w - 12, h // 4, 3, h // 2, GREEN), (w - 12, h // 4, 3, h // 2, None)]
    image, layer = make_image("lighthouse", size, size, (0, 0))
    scribbles = add_scribbles(image, strokes)
    image.set_selected_layers([layer])
    source = read(layer)
    report = {"name": name, "session": True, "method": method, "size": [w, h], "runs": []}
    for edit in [None, *edits]:
        if edit is not None:
            pixels = read(scribbles, channels=4)
            paint(pixels, edit)
            write(scribbles, pixels)
        status, message, seconds = run("patina-segment", image, layer, method=method,
                                       seed=SEED)
        step = {"edit": "first" if edit is None else "added" if edit[4] else "removed",
                "status": status, "message": message, "seconds": round(seconds, 3)}
        report["runs"].append(step)
        if status != "success":
            break
        layers = image.get_layers()
        newest = layers[layers.index(layer) - 1]  # each run adds its layer right above the source
        start = time.perf_counter()
        fresh = patina.segment(source[..., :3], scribbles_over(image, layer), method=method,
                               seed=SEED)
        step.update(fresh_seconds=round(time.perf_counter() - start, 3),
                    agreement=float(np.mean(region_labels(read(newest, channels=4),
                                                          fresh.colors) == fresh.labels)))
    report.update(status=status, message=message)  # the last run's: the first that failed
    report["regions_layers"] = sum(la.get_name().startswith("Patina regions")
                                   for la in image.get_layers())
    image.delete()
    return report


def session_cases():
    yield session_case("segment again after adding and after removing a stroke")


def bench_session(out_path, mode, size, method):
    """For ``benchmarks/bench_hosts.py``: the session case twice in a fresh GIMP, first when
    the session process has yet to start (a user's first run), then with it running, on
    :func:`session_scene.session_strokes`' scene."""
    strokes, edits = session_strokes(size)
    cases = [session_case(f"{label} session process", size, method, strokes, edits)
             for label in ("new", "running")]
    for case in cases:
        case["mode"] = mode
    with open(out_path, "w") as f:
        json.dump({"mode": mode, "cases": cases}, f, indent=1)


PROBE_NOTES = "patina-probe-notes"


def probe_image():
    """A photo layer at (4, 2) with a ``pair`` path, a ``brush`` layer and two ``object`` layers."""
    image, layer = make_image("lighthouse", (48, 32), (60, 40), (4, 2))
    add_path(image, "pair", [(10.0, 6.5), (40.0, 30.0)])
    brush = Gimp.Layer.new(image, "Brush", 56, 38, Gimp.ImageType.RGBA_IMAGE, 100.0,
                           Gimp.LayerMode.NORMAL)
    image.insert_layer(brush, None, 0)
    brush.set_offsets(1, 1)
    paint = np.zeros((38, 56, 4), np.float32)
    paint[5:20, 8:30] = (0, 0, 0, 0.6)  # black paint on transparency: its coverage is the mask
    paint[22:30, 30:50] = (0, 0, 0, 1.0)
    write(brush, paint)
    objects = []
    for name, (w, h), (x, y), value in (("object 1", (5, 4), (10, 12), 0.25),
                                        ("Object b", (7, 3), (-2, 30), 0.75)):
        obj = Gimp.Layer.new(image, name, w, h, Gimp.ImageType.RGBA_IMAGE, 100.0,
                             Gimp.LayerMode.NORMAL)
        image.insert_layer(obj, None, 0)
        obj.set_offsets(x, y)
        write(obj, np.full((h, w, 4), value, np.float32))
        objects.append((name, (x - 4, y - 2), [h, w, 4], value))
    image.set_selected_layers([layer])
    mask = paint[1:33, 3:51, 3]  # over the photo layer (offset (4, 2) - (1, 1))
    return image, layer, mask, objects


def probe_notes(image):
    parasite = image.get_parasite(PROBE_NOTES)
    if parasite is None:
        return None
    import io

    data = bytes(v & 0xFF for v in parasite.get_data())
    with np.load(io.BytesIO(data), allow_pickle=False) as archive:
        return json.loads(str(archive["json"]))


def probe_cases():
    """Every input role and output kind through the plug-in, with the probe job."""
    image, layer, mask, objects = probe_image()
    source = read(layer)
    status, message, _ = run("patina-probe", image, layer, gain=1.0)
    report = {"name": "probe", "probe": True, "status": status, "message": message}
    if status == "success":
        new = image.get_layers()[image.get_layers().index(layer) - 1]
        output = JOBS["probe"].output("Patina probe")
        want = np.clip(source[..., :3] * mask[:, :, None], 0, 1)
        _, lx, ly = layer.get_offsets()
        selection = read(image.get_selection(), lx, ly, 48, 32, 1)[..., 0]
        notes = probe_notes(image)
        # the host's own rendering: multiply at half opacity in linear light
        below, top = srgb_to_linear(source[..., :3]), srgb_to_linear(want)
        weight = output.opacity
        expected = linear_to_srgb(below * (1 - weight) + below * top * weight)
        report.update(
            layer_name=new.get_name(), layer_mode=new.get_mode().value_nick,
            opacity=new.get_opacity(), composite_space=new.get_composite_space().value_nick,
            blend_space=new.get_blend_space().value_nick,
            layer_difference=float(np.max(np.abs(read(new, channels=4)[..., :3] - want))),
            selection_difference=float(np.max(np.abs(selection - mask))),
            notes=notes, expected_pair=[[6.0, 4.5], [36.0, 28.0]],
            expected_objects=[{"name": n, "offset": list(o), "shape": s, "mean": v}
                              for n, o, s, v in objects],
            expected_brush_sum=float(mask.sum()),
            flatten_difference=float(np.max(np.abs(flattened(image, layer, [new]) - expected))))
        # the notes survive saving and opening again; the next run reads them
        path = "/tmp/patina-probe.xcf"
        Gimp.file_save(Gimp.RunMode.NONINTERACTIVE, image, Gio.File.new_for_path(path), None)
        reopened = Gimp.file_load(Gimp.RunMode.NONINTERACTIVE, Gio.File.new_for_path(path))
        photo = next(la for la in reopened.get_layers() if la.get_name() == "photo")
        status, message, _ = run("patina-probe", reopened, photo, gain=1.0)
        report.update(reopened_status=status, reopened_message=message,
                      reopened_notes=probe_notes(reopened))
    yield report
    image, layer, _, _ = probe_image()
    add_path(image, "pair 2", [(1.0, 1.0)])  # a third point
    yield failure_case("probe with three points in 'pair'", "patina-probe", image, layer,
                       "must have exactly two points")
    image, layer, _, _ = probe_image()
    image.remove_layer(next(la for la in image.get_layers() if la.get_name() == "Brush"))
    yield failure_case("probe without a brush layer", "patina-probe", image, layer,
                       "add a layer named 'brush'")


def reflection_image():
    """A 150 x 100 synthetic lake (tests/reflection_scenes.py), its strokes, the water selected."""
    sys.path.insert(0, "/opt/patina/tests")
    from reflection_scenes import make_scene

    scene = make_scene(height=100, width=150, seed=41)
    image = Gimp.Image.new(150, 100, Gimp.ImageBaseType.RGB)
    layer = Gimp.Layer.new(image, "photo", 150, 100, Gimp.ImageType.RGB_IMAGE, 100.0,
                           Gimp.LayerMode.NORMAL)
    image.insert_layer(layer, None, 0)
    write(layer, scene.image)
    strokes = Gimp.Layer.new(image, "scribbles", 150, 100, Gimp.ImageType.RGBA_IMAGE, 100.0,
                             Gimp.LayerMode.NORMAL)
    image.insert_layer(strokes, None, 0)
    write(strokes, scene.strokes)
    image.select_rectangle(Gimp.ChannelOps.REPLACE, 0, scene.shore, 150, 100 - scene.shore)
    return image, layer, scene


def add_object(image, offset):
    """An ``object pole`` layer: a red pole 8 x 40 on transparency at ``offset``."""
    pole = Gimp.Layer.new(image, "object pole", 8, 40, Gimp.ImageType.RGBA_IMAGE, 100.0,
                          Gimp.LayerMode.NORMAL)
    image.insert_layer(pole, None, 0)
    pole.set_offsets(*offset)
    pixels = np.zeros((40, 8, 4), np.float32)
    pixels[:] = (0.9, 0.1, 0.1, 1.0)
    write(pole, pixels)
    return pole, pixels


def reflection_cases():
    """Reflection Matte keeps the matte with the image; Reflection Composite reads it, also
    after saving and opening again, and equals the core."""
    image, layer, scene = reflection_image()
    before, count = raw(layer), len(image.get_layers())
    status, message, seconds = run("patina-reflection-matte", image, layer, flat=True)
    report = {"name": "reflection matte and composite", "reflection": True, "status": status,
              "message": message, "seconds": round(seconds, 2)}
    if status != "success":
        yield report
        return
    source = read(layer)
    matte = patina.reflection_matte(source, scene.region, scribbles_over(image, layer),
                                    flat=True)
    layers = {la.get_name(): la for la in image.get_layers()}
    alpha = read(layers["Patina reflection alpha"], channels=4)
    report.update(
        layers_added=len(image.get_layers()) - count, source_unchanged=raw(layer) == before,
        new_layers=sorted(n for n in layers if n.startswith("Patina")),
        alpha_difference=float(np.max(np.abs(alpha[..., 0] - matte.alpha) * alpha[..., 3])),
        kept=image.get_parasite("patina-reflection matte") is not None)
    pole, pixels = add_object(image, (60, 10))
    times = []
    for offset in ((60, 10), (100, 14)):
        pole.set_offsets(*offset)
        status, message, seconds = run("patina-reflection-composite", image, layer)
        times.append(round(seconds, 3))
        if status != "success":
            report.update(composite_status=status, composite_message=message)
            yield report
            return
        new = next(la for la in image.get_layers()
                   if la.get_name() == "Patina reflection composite")
        full = np.zeros((100, 150, 4), np.float32)
        full[offset[1]:offset[1] + 40, offset[0]:offset[0] + 8] = pixels
        want = matte.composite(source, full)
        report.setdefault("composite_differences", []).append(
            float(np.max(np.abs(read(new, channels=4)[..., :3] - want))))
        keep(f"reflection composite at {offset}", source=source, core=want,
             result=read(new, channels=4), alpha=alpha)
        image.remove_layer(new)
    report.update(composite_status="success", composite_seconds=times,
                  source_unchanged_after=raw(layer) == before)
    path = "/tmp/patina-reflection.xcf"
    Gimp.file_save(Gimp.RunMode.NONINTERACTIVE, image, Gio.File.new_for_path(path), None)
    reopened = Gimp.file_load(Gimp.RunMode.NONINTERACTIVE, Gio.File.new_for_path(path))
    photo = next(la for la in reopened.get_layers() if la.get_name() == "photo")
    status, message, _ = run("patina-reflection-composite", reopened, photo)
    report.update(reopened_status=status, reopened_message=message)
    yield report
    image, layer, _ = reflection_image()
    Gimp.Selection.none(image)
    yield failure_case("reflection matte without a selection", "patina-reflection-matte",
                       image, layer, "make a selection first")
    image, layer, _ = reflection_image()
    image.remove_layer(next(la for la in image.get_layers() if la.get_name() == "scribbles"))
    yield failure_case("reflection matte without scribbles", "patina-reflection-matte",
                       image, layer, "scribbles")
    image, layer, _ = reflection_image()
    yield failure_case("reflection composite before the matte", "patina-reflection-composite",
                       image, layer, "'object'")


def mode_cases(mode):
    """With the bridge's Python broken in the config, only the bridge mode fails."""
    config = "/root/.config/GIMP/3.0/plug-ins/patina-gimp/patina-config.json"
    with open(config) as f:
        saved = f.read()
    try:
        with open(config, "w") as f:
            json.dump({**json.loads(saved), "python": "/nonexistent/python3"}, f)
        image, layer, _, _ = stains_image("U8_NON_LINEAR")
        status, message, _ = run("patina-water-stains", image, layer, water_amount=20.0,
                                 color=STAIN)
    finally:
        with open(config, "w") as f:
            f.write(saved)
    yield {"name": "broken bridge config", "status": status, "message": message,
           "mode_probe": True}


def gear_pixels():
    """The rusty gear of the wool-mill sample, 80 x 80 (every second pixel of a crop)."""
    return load_sample("wool_mill_machine")[190:350:2, 5:165:2, :3]


GEAR_LEAST, GEAR_MOST = (19, 28), (36, 24)   # green paint, rust (in the 80 x 80 gear)


def weathering_image(precision="U8_NON_LINEAR", offset=(3, 2), alpha=False, path=True,
                     selection=(8, 6, 70, 70)):
    """The gear on an offset layer, a selection (image pixels) and the path 'weathering'."""
    image, layer = make_image(gear_pixels(), (80, 80), (90, 88), offset, precision, alpha)
    ox, oy = offset
    if path:
        add_path(image, "weathering", [(ox + GEAR_LEAST[0], oy + GEAR_LEAST[1]),
                                       (ox + GEAR_MOST[0], oy + GEAR_MOST[1])])
    if selection is not None:
        image.select_rectangle(Gimp.ChannelOps.REPLACE, *selection)
    image.set_selected_layers([layer])
    return image, layer, (rect_mask(layer, selection) if selection is not None else None)


def add_grey_layer(image, name, values, offset=(0, 0)):
    """An opaque grey layer ``name`` (values H x W in [0, 1]) at ``offset``."""
    h, w = values.shape
    layer = Gimp.Layer.new(image, name, w, h, Gimp.ImageType.RGB_IMAGE, 100.0,
                           Gimp.LayerMode.NORMAL)
    image.insert_layer(layer, None, 0)
    layer.set_offsets(*offset)
    write(layer, np.repeat(values[:, :, None], 3, axis=2).astype(np.float32))
    return layer


def brush_image():
    """:func:`weathering_image` with a grey ``brush`` layer; also the brush over the layer."""
    image, layer, mask = weathering_image()
    kw = np.zeros((88, 90), np.float32)
    kw[20:50, 10:45] = 1.0
    add_grey_layer(image, "brush", kw)
    image.set_selected_layers([layer])
    _, lx, ly = layer.get_offsets()
    return image, layer, mask, kw[ly:ly + 80, lx:lx + 80]


def transfer_image():
    """A lighthouse layer, a selection on it, the gear's rust as the layer 'exemplar rust' (a
    disc on transparency) with its path 'exemplar'; also the selection over the layer and
    the disc."""
    image, layer = make_image("lighthouse", (64, 48), (90, 88), (2, 30))
    image.select_rectangle(Gimp.ChannelOps.REPLACE, 10, 34, 50, 40)
    target_mask = rect_mask(layer, (10, 34, 50, 40))
    exemplar = Gimp.Layer.new(image, "exemplar rust", 80, 80, Gimp.ImageType.RGBA_IMAGE,
                              100.0, Gimp.LayerMode.NORMAL)
    image.insert_layer(exemplar, None, 0)
    exemplar.set_offsets(5, 0)
    yy, xx = np.mgrid[:80, :80]
    disc = ((xx - 40) ** 2 + (yy - 40) ** 2 <= 36 ** 2).astype(np.float32)
    write(exemplar, np.concatenate([gear_pixels(), disc[:, :, None]], axis=2))
    add_path(image, "exemplar", [(5 + GEAR_LEAST[0], GEAR_LEAST[1]),
                                 (5 + GEAR_MOST[0], GEAR_MOST[1])])
    image.set_selected_layers([layer])
    return image, layer, target_mask, disc


def weathering_cases(precisions=("U8_NON_LINEAR", "U16_PERCEPTUAL", "FLOAT_LINEAR")):
    for precision in precisions:
        image, layer, mask = weathering_image(precision)
        yield success_case(
            f"weather {precision}", "patina-weather", image, layer,
            lambda s, m=mask: (patina.weather(s, m, GEAR_LEAST, GEAR_MOST, amount=0.8,
                                              seed=SEED).image, None),
            precision, "Patina weathered", amount=0.8, seed=SEED)
    image, layer, mask = weathering_image("U16_LINEAR", offset=(-5, 7), alpha=True)
    yield success_case(
        "deweather, no details, offset outside the canvas, alpha", "patina-deweather", image,
        layer, lambda s: (patina.deweather(s, mask, GEAR_LEAST, GEAR_MOST, amount=0.7,
                                           geometric_details=False, seed=SEED).image, None),
        "U16_LINEAR", "Patina deweathered", amount=0.7, geometric_details=False, seed=SEED)
    # The brush, twice on the same layer: the second run reuses the session's preprocessing.
    image, layer, mask, brush = brush_image()
    for run_no in (1, 2):
        yield success_case(
            f"weathering brush, run {run_no}", "patina-weathering-brush", image, layer,
            lambda s: (patina.weather(s, mask, GEAR_LEAST, GEAR_MOST, amount=0.9, brush=brush,
                                      seed=SEED).image, None),
            layer_name="Patina weathering brush", amount=0.9, seed=SEED)
        for done in image.get_layers():  # so that GIMP need not number the next one's name
            if done.get_name() == "Patina weathering brush":
                done.set_name(f"brush run {run_no}")
    # Transfer: the gear's rust onto a lighthouse layer.
    image, layer, target_mask, disc = transfer_image()
    yield success_case(
        "weathering transfer from an exemplar layer", "patina-weathering-transfer", image,
        layer, lambda s: (patina.weathering_transfer(
            s, target_mask, gear_pixels(), disc >= 0.5, GEAR_LEAST, GEAR_MOST, amount=0.2,
            seed=SEED).image, None),
        layer_name="Patina weathering transfer", amount=0.2, seed=SEED)
    # bad inputs
    image, layer, _ = weathering_image(path=False)
    yield failure_case("weather without the path", "patina-weather", image, layer,
                       "name it 'weathering'")
    image, layer, _ = weathering_image(selection=None)
    yield failure_case("weather without a selection", "patina-weather", image, layer,
                       "make a selection first")
    image, layer, _ = weathering_image()
    yield failure_case("weathering brush without a brush layer", "patina-weathering-brush",
                       image, layer, "layer named 'brush'")
    image, layer, _ = weathering_image()
    add_path(image, "weathering 2", [(10, 10), (20, 20)])
    yield failure_case("weather with a path of four points", "patina-weather", image, layer,
                       "exactly two points")
    image, layer, _ = weathering_image(selection=(60, 60, 20, 20))  # picks outside it
    yield failure_case("weather with the points outside the selection", "patina-weather",
                       image, layer, "expected a sample inside the region of interest")


def choice_cases():
    """Layers and paths chosen as the procedures' arguments, whatever their names; decoys with
    the roles' names are there to be ignored."""
    image, layer = scribbled_image()
    strokes_layer = next(la for la in image.get_layers() if la.get_name() == "scribbles")
    strokes_layer.set_name("my strokes")
    strokes = scribbles_over(image, layer, "my strokes")
    add_scribbles(image, [(2, 2, 40, 20, RED)])  # a decoy named scribbles: one colour
    image.set_selected_layers([layer])
    yield success_case(
        "segment with a chosen strokes layer", "patina-segment", image, layer,
        lambda s: (with_alpha(patina.segment(s[..., :3], strokes, method="ip",
                                             seed=SEED).label_image(), s), None),
        layer_name="Patina regions", method="ip", seed=SEED, scribbles_layer=strokes_layer)
    image, layer, paths, drawn = stains_image("U8_NON_LINEAR")
    ox, oy = layer.get_offsets()[1:]
    drip_points = [(ox + 10, oy + 6), (ox + 30, oy + 8)]
    drip = add_path(image, "drip", drip_points)
    yield success_case(
        "water-stains with a chosen source path", "patina-water-stains", image, layer,
        stains_reference(layer, (drip, paths[1]), (drip_points, drawn[1])),
        layer_name="Patina water stains", water_amount=80.0, seed=SEED, color=STAIN,
        source_path=drip)
    image, layer, mask = weathering_image(path=False)
    ox, oy = layer.get_offsets()[1:]
    points = add_path(image, "gear points", [(ox + GEAR_LEAST[0], oy + GEAR_LEAST[1]),
                                             (ox + GEAR_MOST[0], oy + GEAR_MOST[1])])
    yield success_case(
        "weather with a chosen path", "patina-weather", image, layer,
        lambda s: (patina.weather(s, mask, GEAR_LEAST, GEAR_MOST, amount=0.8,
                                  seed=SEED).image, None),
        layer_name="Patina weathered", amount=0.8, seed=SEED, weathering_path=points)
    # bad choices
    image, layer = scribbled_image()
    yield failure_case("segment with the photograph chosen as its strokes", "patina-segment",
                       image, layer, "the strokes layer chosen is the layer the filter runs on",
                       scribbles_layer=layer)
    image, layer, _ = weathering_image()
    three = add_path(image, "three", [(10, 10), (20, 20), (30, 10)])
    yield failure_case("weather with a chosen path of three points", "patina-weather", image,
                       layer, "the weathering path chosen must have exactly two points",
                       weathering_path=three)


def main(out_path, mode, groups=("mode", "probe", "stains", "propagation", "session",
                                 "reflection", "weathering", "choice"), precisions=None):
    global LAYERS_DIR
    LAYERS_DIR = out_path.removesuffix(".json") + "-layers"
    cases = []
    precisions = precisions or (list(PRECISIONS) if mode == "in-process" else [
        "U8_NON_LINEAR", "U16_LINEAR", "FLOAT_PERCEPTUAL"])
    generators = {"mode": lambda: mode_cases(mode), "stains": lambda: stains_cases(precisions),
                  "propagation": propagation_cases, "probe": probe_cases,
                  "session": session_cases, "reflection": reflection_cases,
                  "weathering": weathering_cases, "choice": choice_cases}
    for group in groups:
        iterator = generators[group]()
        while True:
            try:
                case = next(iterator)
            except StopIteration:
                break
            except Exception:
                cases.append({"name": f"{group}: harness error", "status": "harness",
                              "message": traceback.format_exc()})
                break
            case["mode"] = mode
            cases.append(case)
    for image in Gimp.get_images():
        image.delete()
    with open(out_path, "w") as f:
        json.dump({"mode": mode, "cases": cases}, f, indent=1)
