"""Cases run inside Krita 5.2 (a startup extension under ``xvfb-run -a krita --nosplash``).

Each case builds a document from a bundled sample, runs one job through
``patina_krita.run`` as a script would, and saves what the test needs as .npy
files: the inputs as Krita stores them (decoded here with numpy, independently
of the plug-in: BGRA for integers, RGBA for floats, linear profiles to the sRGB
encoding), the new layers, the selection and the flattened image. It records
the layers' names and places, whether the source's stored bytes changed, and,
for bad inputs, the message and whether the document is as it was.
``krita_reference.py`` then computes the core's output on the saved inputs
(in the root's Python, as the bridge runs it) and ``test_krita.py`` asserts.

Never imports the core: in bridge mode Krita's Python must not see it.
"""

import io
import json
import os
import sys
import time
import traceback

import numpy as np
from krita import Krita, Selection
from PIL import Image
from PyQt5.QtCore import QTimer
from PyQt5.QtWidgets import QApplication

SAMPLES = "/opt/patina/core/patina/samples"
SEED = 3
STAIN = [75 / 255, 63 / 255, 48 / 255]
RED, BLUE, GREEN = (230, 25, 25), (25, 50, 230), (25, 204, 50)
LINEAR = ("sRGB-elle-V2-g10.icc",)
SRGB = "sRGB-elle-V2-srgbtrc.icc"
DTYPES = {"U8": np.uint8, "U16": np.uint16, "F16": np.float16, "F32": np.float32}


def decode(data: bytes, depth: str, profile: str, w: int, h: int) -> np.ndarray:
    """Krita's stored RGBA bytes as float32 RGBA in the sRGB encoding."""
    values = np.frombuffer(data, DTYPES[depth]).reshape(h, w, 4).astype(np.float32)
    if depth in ("U8", "U16"):
        values = values[..., [2, 1, 0, 3]] / np.iinfo(DTYPES[depth]).max
    if profile in LINEAR:
        c = np.clip(values[..., :3], 0, 1)
        values[..., :3] = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
    return values


def pixels(doc, node):
    return decode(bytes(node.pixelData(0, 0, doc.width(), doc.height())), node.colorDepth(),
                  node.colorProfile(), doc.width(), doc.height())


def krita_srgb(doc, node):
    """The node's pixels as the plug-in gets them: as stored (scaled) at U8, U16 and F32
    with the sRGB curve, else converted by Krita to F32 sRGB (in a scratch document)."""
    w, h = doc.width(), doc.height()
    data = bytes(node.pixelData(0, 0, w, h))
    if node.colorDepth() != "F16" and node.colorProfile() == SRGB:
        return decode(data, node.colorDepth(), SRGB, w, h)
    scratch = Krita.instance().createDocument(w, h, "convert", "RGBA", node.colorDepth(),
                                              node.colorProfile(), 72.0)
    try:
        layer = scratch.createNode("pixels", "paintlayer")
        layer.setPixelData(data, 0, 0, w, h)
        scratch.rootNode().addChildNode(layer, None)
        scratch.waitForDone()
        assert scratch.setColorSpace("RGBA", "F32", SRGB)
        scratch.waitForDone()
        return decode(bytes(layer.pixelData(0, 0, w, h)), "F32", SRGB, w, h)
    finally:
        scratch.close()


def flattened(doc):
    """The image as Krita renders it, with the vector layers (the control lines) hidden."""
    for node in doc.rootNode().childNodes():
        if node.type() == "vectorlayer":
            node.setVisible(False)
    doc.refreshProjection()
    return decode(bytes(doc.pixelData(0, 0, doc.width(), doc.height())), doc.colorDepth(),
                  doc.colorProfile(), doc.width(), doc.height())


def encode_u8(rgba: np.ndarray) -> bytes:
    """Float RGBA in [0, 1] as Krita's U8 BGRA bytes."""
    return np.round(rgba[..., [2, 1, 0, 3]] * 255).astype(np.uint8).tobytes()


def sample(name, w, h):
    with Image.open(f"{SAMPLES}/{name}") as im:
        rgb = np.asarray(im.convert("RGB"), np.float32) / 255
    step = max(1, min(rgb.shape[0] // h, rgb.shape[1] // w))
    return rgb[::step, ::step][:h, :w]


def make_doc(name, w=48, h=32, depth="U8", profile=None, alpha=False, res=72.0, rgb=None):
    """A document whose ``photo`` layer holds a sample (or ``rgb``), 8 bits."""
    app = Krita.instance()
    doc = app.createDocument(w, h, name, "RGBA", "U8", SRGB, res)
    if rgb is None:
        rgb = sample("lighthouse.jpg" if name != "stains" else "cement_blocks.jpg", w, h)
    a = np.linspace(0.4, 1.0, w, dtype=np.float32)[None, :, None] if alpha else np.ones((1, 1, 1))
    rgba = np.concatenate([rgb, np.broadcast_to(a, (h, w, 1)).astype(np.float32)], axis=2)
    photo = doc.rootNode().childNodes()[0]
    photo.setName("photo")
    photo.setPixelData(encode_u8(rgba), 0, 0, w, h)
    return doc, photo


def add_paint_layer(doc, name, rgba):
    """A paint layer ``name`` (float RGBA over the canvas) on top."""
    layer = doc.createNode(name, "paintlayer")
    layer.setPixelData(encode_u8(rgba), 0, 0, doc.width(), doc.height())
    doc.rootNode().addChildNode(layer, None)
    doc.waitForDone()
    return layer


def add_scribbles(doc, strokes):
    """A ``scribbles`` paint layer with rectangles ``(x, y, w, h, rgb255)`` on transparency."""
    rgba = np.zeros((doc.height(), doc.width(), 4), np.float32)
    for x, y, sw, sh, color in strokes:
        rgba[y:y + sh, x:x + sw] = (*(c / 255 for c in color), 1)
    layer = doc.createNode("scribbles", "paintlayer")
    layer.setPixelData(encode_u8(rgba), 0, 0, doc.width(), doc.height())
    doc.rootNode().addChildNode(layer, None)
    doc.waitForDone()
    return layer


def scribbled(depth="U8", profile=None, alpha=False):
    doc, _ = make_doc("scribbled", alpha=alpha)
    add_scribbles(doc, [(5, 4, 12, 3, RED), (32, 21, 10, 4, BLUE), (22, 11, 3, 8, GREEN)])
    return convert(doc, depth, profile)


def convert(doc, depth, profile=None):
    if depth != "U8" or profile:
        assert doc.setColorSpace("RGBA", depth, profile or "sRGB-elle-V2-g10.icc")
        doc.waitForDone()
    return doc, doc.nodeByName("photo")


def add_lines(doc, name, lines, move=(0, 0), closed=False):
    """A vector layer ``name`` with straight polylines given in pixels (stored in points)."""
    layer = doc.createVectorLayer(name)
    doc.rootNode().addChildNode(layer, None)
    scale = 72.0 / doc.xRes()
    paths = []
    for i, line in enumerate(lines):
        d = "M " + " L ".join(f"{(x - move[0]) * scale} {(y - move[1]) * scale}" for x, y in line)
        paths.append(f'<path id="{name}-{i}" d="{d}{" Z" if closed else ""}" '
                     'stroke="black" fill="none"/>')
    w, h = doc.width() * scale, doc.height() * scale
    layer.addShapesFromSvg(f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}pt" '
                           f'height="{h}pt" viewBox="0 0 {w} {h}">{"".join(paths)}</svg>')
    if move != (0, 0):
        layer.move(*move)
    doc.waitForDone()
    return layer


def layer_names(node):
    """The names of the node and its sibling layers (not the selection's mask), bottom first."""
    return [n.name() for n in node.parentNode().childNodes() if n.type() != "selectionmask"]


def select_rect(doc, x, y, w, h):
    selection = Selection()
    selection.select(x, y, w, h, 255)
    doc.setSelection(selection)


def state(doc):
    """What must not change on a failed run: the layers, their bytes, the selection."""
    def walk(node):
        for child in node.childNodes():
            yield (child.name(), child.type(),
                   bytes(child.pixelData(0, 0, doc.width(), doc.height())))
            yield from walk(child)

    selection = doc.selection()
    return (list(walk(doc.rootNode())),
            None if selection is None else bytes(selection.pixelData(0, 0, doc.width(),
                                                                      doc.height())))


GEAR_POINTS = ((19, 28), (36, 24))   # green paint, rust (in the 80 x 80 gear)


def gear():
    """The rusty gear of the wool-mill sample, 80 x 80 (every second pixel of a crop)."""
    with Image.open(f"{SAMPLES}/wool_mill_machine.jpg") as im:
        rgb = np.asarray(im.convert("RGB"), np.float32) / 255
    return rgb[190:350:2, 5:165:2]


def weathering_doc(depth="U8", profile=None, path=True, selection=True, rect=(5, 4, 70, 70),
                   brush=False):
    """The gear, a selection, the vector layer 'weathering' (and a grey 'brush' layer)."""
    doc, _ = make_doc("weathering", 80, 80, rgb=gear())
    if path:
        add_lines(doc, "weathering", [GEAR_POINTS])
    if selection:
        select_rect(doc, *rect)
    if brush:
        kw = np.zeros((80, 80, 4), np.float32)
        kw[..., 3] = 1
        kw[18:48, 7:42, :3] = 1
        add_paint_layer(doc, "brush", kw)
    return convert(doc, depth, profile)


def transfer_doc(exemplar_path=True):
    """A lighthouse, a selection on it and the gear's rust as the layer 'exemplar rust' (a
    disc on transparency at (5, 0)) with its path 'exemplar'."""
    doc, photo = make_doc("transfer", 90, 88)
    yy, xx = np.mgrid[:80, :80]
    disc = ((xx - 40) ** 2 + (yy - 40) ** 2 <= 36 ** 2).astype(np.float32)
    rust = np.zeros((88, 90, 4), np.float32)
    rust[:80, 5:85] = np.concatenate([gear(), disc[:, :, None]], axis=2)
    add_paint_layer(doc, "exemplar rust", rust)
    if exemplar_path:
        add_lines(doc, "exemplar", [[(5 + x, y) for x, y in GEAR_POINTS]])
    select_rect(doc, 10, 34, 50, 40)
    return doc, photo


def reflection_doc(selection=True, strokes=True):
    """A 150 x 100 synthetic lake (tests/reflection_scenes.py, numpy only), its strokes on
    'scribbles', the water selected."""
    sys.path.insert(0, "/opt/patina/tests")
    from reflection_scenes import make_scene

    scene = make_scene(height=100, width=150, seed=41)
    doc, photo = make_doc("reflection", 150, 100, rgb=scene.image)
    if strokes:
        add_paint_layer(doc, "scribbles", scene.strokes)
    if selection:
        select_rect(doc, 0, scene.shore, 150, 100 - scene.shore)
    return doc, photo, scene


class Runner:
    def __init__(self, out, mode):
        import patina_krita

        self.krita = patina_krita
        self.out, self.mode = out, mode
        self.cases = []

    def save(self, case, key, array):
        path = f"{self.out}/{case['name'].replace(' ', '_')}-{key}.npy"
        np.save(path, np.asarray(array, np.float32))
        case.setdefault("files", {})[key] = path

    def success(self, name, job, doc, photo, inputs=None, paths=None, selection=False,
                flatten=False, note=None, chosen=None, **params):
        """Run ``job``; save its inputs and first new layer for the reference (``note``: more
        for it, such as the case whose inputs made the matte; ``chosen``: the layers and
        paths chosen for its inputs, by choice name)."""
        chosen = chosen or {}
        case = {"name": name, "job": job, "params": params, "depth": doc.colorDepth(),
                "profile": doc.colorProfile(), "paths": paths or {}, **(note or {}),
                "chosen": {key: item.name() for key, item in chosen.items()}}
        # The source as the plug-in gets it from Krita (its colour management to F32 sRGB for
        # F16 and linear documents), and decoded here: weathering's synthesis picks other
        # sources on 1e-4 differences, so its reference needs the former.
        self.save(case, "source", pixels(doc, photo))
        self.save(case, "source_krita", krita_srgb(doc, photo))
        for key, node_name in (inputs or {}).items():
            self.save(case, key, pixels(doc, doc.nodeByName(node_name)))
        if doc.selection() is not None:
            mask = np.frombuffer(bytes(doc.selection().pixelData(0, 0, doc.width(),
                                                                 doc.height())), np.uint8)
            self.save(case, "region", mask.reshape(doc.height(), doc.width()) / 255)
        before = bytes(photo.pixelData(0, 0, doc.width(), doc.height()))
        names = layer_names(photo)
        start = time.perf_counter()
        try:
            added = self.krita.run(job, doc, node=photo, **params, **chosen)
        except Exception as err:
            case.update(status="error", message=f"{type(err).__name__}: {err}",
                        trace=traceback.format_exc())
            return self.cases.append(case)
        siblings = layer_names(photo)
        top = added[0] if len(added) == 1 else added[0].parentNode()  # several: in a group
        case.update(status="success", seconds=round(time.perf_counter() - start, 3),
                    added=[n.name() for n in added], top=[top.name(), top.type()],
                    layers_added=len(siblings) - len(names),
                    above_source=siblings.index(top.name()) == names.index("photo") + 1,
                    source_unchanged=before == bytes(photo.pixelData(0, 0, doc.width(),
                                                                     doc.height())),
                    result_depth=added[0].colorDepth(), result_profile=added[0].colorProfile(),
                    blending=added[0].blendingMode(), opacity=added[0].opacity())
        self.save(case, "result", pixels(doc, added[0]))
        if selection:
            mask = np.frombuffer(bytes(doc.selection().pixelData(0, 0, doc.width(),
                                                                 doc.height())), np.uint8)
            self.save(case, "selection", mask.reshape(doc.height(), doc.width()) / 255)
        if flatten:
            self.save(case, "flattened", flattened(doc))
        self.cases.append(case)
        return added

    def failure(self, name, job, doc, expect, node=None, **params):
        node = node or doc.nodeByName("photo")
        before = state(doc)
        try:
            self.krita.run(job, doc, node=node, **params)
            status, message = "success", ""
        except self.krita.JobError as err:
            status, message = "error", str(err)
        except Exception as err:
            status, message = "crash", f"{type(err).__name__}: {err}\n{traceback.format_exc()}"
        self.cases.append({"name": name, "job": job, "status": status, "message": message,
                           "expect": expect, "unchanged": state(doc) == before})

    def undo(self):
        """One Edit > Undo after a run removes its layers and leaves the rest as it was."""
        self.undo_case("recolor", scribbled, method="ip", seed=SEED)

    def undo_case(self, job, build, **params):
        """Run ``job`` on the document ``build()`` makes (shown in a view, as a user's), then
        Edit > Undo until the document is as before (at most four times): the count."""
        doc, photo = build()
        window = Krita.instance().activeWindow()
        window.showView(window.addView(doc))
        window.activate()  # Krita's "current" window is the one with the focus
        window.qwindow().activateWindow()
        QApplication.processEvents()
        doc.setActiveNode(photo)  # works for the document in the current window's view only
        QApplication.processEvents()
        active = doc.activeNode()
        before = state(doc)
        # on the active layer, as the docker runs; without a window manager Xvfb may give
        # no window the focus, and then the layer is named
        try:
            self.krita.run(job, doc, node=None if active else photo, **params)
        except Exception as err:
            return self.cases.append({"name": f"undo {job}", "job": job, "status": "error",
                                      "message": f"{type(err).__name__}: {err}"})
        after_run = len(state(doc)[0])
        undos, nodes = 0, []
        while undos < 4 and state(doc) != before:
            Krita.instance().action("edit_undo").trigger()
            doc.waitForDone()
            undos += 1
            nodes.append([name for name, _, _ in state(doc)[0]])
        self.cases.append({"name": f"undo {job}", "job": job, "status": "undo",
                           "active": None if active is None else active.name(),
                           "layers_after_run": after_run - len(before[0]), "undos": undos,
                           "nodes_after_each_undo": nodes, "restored": state(doc) == before})

    # ----------------------------------------------------------------------

    def propagation(self):
        strokes = {"scribbles": "scribbles"}
        doc, photo = scribbled()
        self.success("segment ip select 1", "segment", doc, photo, strokes, selection=True,
                     method="ip", select_label=1, seed=SEED)
        doc, photo = scribbled(alpha=True)
        self.success("segment deepprop alpha", "segment", doc, photo, strokes, seed=SEED)
        doc, photo = scribbled()
        self.success("colorize levin", "colorize", doc, photo, strokes, method="levin",
                     seed=SEED)
        for depth in ("U8", "U16", "F16", "F32"):
            doc, photo = scribbled(depth)
            self.success(f"recolor {depth}", "recolor", doc, photo, strokes, method="ip",
                         seed=SEED)
        doc, photo = scribbled("U16", SRGB)
        self.success("recolor U16 srgb", "recolor", doc, photo, strokes, method="ip", seed=SEED)
        doc, photo = scribbled()
        select_rect(doc, 10, 6, 30, 20)
        self.success("tone in selection", "tone", doc, photo, strokes, method="ip",
                     exposure="1, -1, 0.5", seed=SEED)
        doc, photo = scribbled()  # its strokes renamed and chosen; a decoy named scribbles
        mine = doc.nodeByName("scribbles")
        mine.setName("my strokes")
        add_scribbles(doc, [(2, 2, 40, 20, RED)])
        self.success("segment with a chosen strokes layer", "segment", doc, photo,
                     {"scribbles": "my strokes"}, chosen={"scribbles_layer": mine},
                     method="ip", seed=SEED)

    def stains(self):
        source, terminal = [(4, 3), (40, 3)], [(1, 27), (46, 27)]
        doc, photo = make_doc("stains", res=144.0)
        add_lines(doc, "source 1", [source])
        add_lines(doc, "terminal", [terminal], move=(2, 1))
        self.success("water-stains 144 ppi, moved terminal", "water_stains", doc, photo,
                     paths={"source": [source], "terminal": [terminal]}, flatten=True,
                     water_amount=80.0, seed=SEED, color=STAIN)
        doc, photo = make_doc("stains", alpha=True)
        add_lines(doc, "source 1", [source])
        corners = [(2, 2), (46, 2), (44, 30), (4, 30)]
        add_lines(doc, "mesh", [corners], closed=True)
        doc, photo = convert(doc, "F32")
        self.success("water-stains F32 mesh alpha", "water_stains", doc, photo,
                     paths={"source": [source], "mesh": [corners]},
                     water_amount=80.0, seed=SEED, color=STAIN)
        drip = [(10, 6), (30, 8)]
        doc, photo = make_doc("stains")
        add_lines(doc, "source 1", [source])
        add_lines(doc, "terminal", [terminal])
        chosen = add_lines(doc, "drip", [drip])
        self.success("water-stains with a chosen source path", "water_stains", doc, photo,
                     paths={"source": [drip], "terminal": [terminal]},
                     chosen={"source_path": chosen}, water_amount=80.0, seed=SEED, color=STAIN)

    def probe(self):
        """Every input role and output kind through the plug-in, with the probe job
        (``tests/hosts/probe_job.py``: a multiply layer at half opacity, the brush as the
        selection, notes of what it saw kept with the document)."""
        doc, photo = make_doc("probe")
        add_lines(doc, "pair", [[(5, 6), (40, 20)]])
        brush = np.zeros((32, 48, 4), np.float32)
        brush[8:18, 10:30] = 1
        layer = doc.createNode("brush", "paintlayer")
        layer.setPixelData(encode_u8(brush), 0, 0, 48, 32)
        doc.rootNode().addChildNode(layer, None)
        piece = np.zeros((32, 48, 4), np.float32)
        piece[4:9, 30:36] = (0.2, 0.4, 0.6, 1)
        layer = doc.createNode("object 1", "paintlayer")
        layer.setPixelData(encode_u8(piece), 0, 0, 48, 32)
        doc.rootNode().addChildNode(layer, None)
        doc.waitForDone()
        source = pixels(doc, photo)
        runs = []
        for _ in range(2):  # the second run reads the notes the first kept
            try:
                (added,) = self.krita.run("probe", doc, node=photo, gain=1.0)
            except Exception as err:
                return self.cases.append({"name": "probe", "status": "error",
                                          "message": f"{type(err).__name__}: {err}"})
            data = bytes(doc.annotation("patina-probe-notes"))
            with np.load(io.BytesIO(data)) as notes:
                runs.append(json.loads(str(notes["json"])))
        want = source.copy()
        want[..., :3] = np.clip(source[..., :3] * brush[..., 3:], 0, 1)
        want[..., 3] = 1
        mask = np.frombuffer(bytes(doc.selection().pixelData(0, 0, 48, 32)), np.uint8)
        self.cases.append({
            "name": "probe", "status": "probe", "notes": runs,
            "blending": added.blendingMode(), "opacity": added.opacity(),
            "max_difference": float(np.abs(pixels(doc, added) - want).max()),
            "selection_difference": float(np.abs(mask.reshape(32, 48) / 255
                                                 - brush[..., 3]).max())})
        doc, _ = make_doc("probe")
        add_lines(doc, "pair", [[(5, 6), (40, 20), (30, 30)]])
        self.failure("probe with three points in 'pair'", "probe", doc, "exactly two points")

    # -- weathering (thesis chapter 4) ---------------------------------------

    def weathering(self):
        amounts = {"weather": 0.8, "deweather": 0.7}
        for job, depth, profile, details in (("weather", "U8", None, True),
                                             ("weather", "U16", None, True),
                                             ("deweather", "F32", SRGB, False)):
            doc, photo = weathering_doc(depth, profile)
            self.success(f"{job} {depth}{' srgb' if profile else ''}"
                         f"{'' if details else ' no details'}", job, doc, photo,
                         paths={"weathering": list(GEAR_POINTS)}, amount=amounts[job],
                         geometric_details=details, seed=SEED)
        # the brush, twice on the same layer: the second run reuses the session's preprocessing
        doc, photo = weathering_doc(brush=True)
        for run_no in (1, 2):
            added = self.success(f"weathering brush, run {run_no}", "weathering_brush", doc,
                                 photo, {"brush": "brush"},
                                 paths={"weathering": list(GEAR_POINTS)}, amount=0.9, seed=SEED)
            if added:
                added[0].setName(f"brush run {run_no}")
        doc, photo = transfer_doc()
        self.success("weathering transfer from an exemplar layer", "weathering_transfer", doc,
                     photo, {"exemplar": "exemplar rust"},
                     paths={"exemplar": [[5 + x, y] for x, y in GEAR_POINTS]}, amount=0.2,
                     seed=SEED)
        doc, _ = weathering_doc(path=False)
        self.failure("weather without the path", "weather", doc,
                     "on a vector layer named 'weathering'")
        doc, _ = weathering_doc(selection=False)
        self.failure("weather without a selection", "weather", doc, "make a selection first")
        doc, _ = weathering_doc()
        self.failure("weathering brush without a brush layer", "weathering_brush", doc,
                     "layer named 'brush'")
        doc, _ = weathering_doc()
        add_lines(doc, "weathering 2", [[(10, 10), (20, 20)]])
        self.failure("weather with a path of four points", "weather", doc, "exactly two points")
        doc, _ = weathering_doc(rect=(60, 60, 20, 20))
        self.failure("weather with the points outside the selection", "weather", doc,
                     "expected a sample inside the region of interest")
        doc, _ = transfer_doc(exemplar_path=False)
        self.failure("transfer without the exemplar path", "weathering_transfer", doc,
                     "on a vector layer named 'exemplar'")
        for job, build in (("weather", weathering_doc),
                           ("weathering_brush", lambda: weathering_doc(brush=True)),
                           ("weathering_transfer", transfer_doc)):
            self.undo_case(job, build, seed=SEED)

    # -- reflection (thesis chapter 5) ----------------------------------------

    def reflection(self):
        doc, photo, _ = reflection_doc()
        case = self.success("reflection matte", "reflection_matte", doc, photo,
                            {"scribbles": "scribbles"}, flat=True)
        if not case:
            return
        matte_case = self.cases[-1]
        for node in case[1:]:  # the reflection and the transmission layers too
            self.save(matte_case, node.name().replace(" ", "_"), pixels(doc, node))
        matte_case["kept"] = "patina-reflection matte" in doc.annotationTypes()
        pole = np.zeros((doc.height(), doc.width(), 4), np.float32)
        pole[10:50, 60:68] = (0.9, 0.1, 0.1, 1.0)
        layer = add_paint_layer(doc, "object pole", pole)
        for name, move in (("reflection composite", None),
                           ("reflection composite, object moved", (40, 4))):
            if move:
                layer.move(*move)
                doc.waitForDone()
            added = self.success(name, "reflection_composite", doc, photo,
                                 {"object": layer.name()}, note={"matte": matte_case["name"]})
            if added:
                added[0].remove()
                doc.waitForDone()
        path = f"{self.out}/reflection.kra"
        app = Krita.instance()
        app.setBatchmode(True)  # no dialogs while saving and opening
        try:
            saved = doc.saveAs(path)
            reopened = app.openDocument(path)
        finally:
            app.setBatchmode(False)
        if reopened is None:
            return self.cases.append({"name": "reflection composite after save and reopen",
                                      "status": "error", "message": f"saveAs gave {saved}, "
                                      f"openDocument gave None"})
        reopened.waitForDone()
        matte_case["annotations_after_save"] = list(reopened.annotationTypes())
        self.success("reflection composite after save and reopen", "reflection_composite",
                     reopened, reopened.nodeByName("photo"), {"object": "object pole"},
                     note={"matte": matte_case["name"], "reopened": True})
        doc, _, _ = reflection_doc(selection=False)
        self.failure("reflection matte without a selection", "reflection_matte", doc,
                     "make a selection first")
        doc, _, _ = reflection_doc(strokes=False)
        self.failure("reflection matte without scribbles", "reflection_matte", doc, "scribbles")
        doc, _, _ = reflection_doc()
        add_paint_layer(doc, "object pole", pole)
        self.failure("reflection composite before the matte", "reflection_composite", doc,
                     "run the job that makes it")
        doc, _, _ = reflection_doc()
        self.failure("reflection composite without an object layer", "reflection_composite",
                     doc, "'object'")
        self.undo_case("reflection_matte", lambda: reflection_doc()[:2], flat=True)

    def failures(self):
        doc, photo = scribbled()
        self.failure("the photograph chosen as its strokes", "segment", doc,
                     "the strokes layer chosen is the layer the job runs on",
                     scribbles_layer=photo)
        doc, _ = make_doc("plain")
        self.failure("segment without scribbles", "segment", doc, "add a layer named "
                     "'scribbles'")
        doc, _ = make_doc("stains")
        add_lines(doc, "terminal", [[(1, 27), (46, 27)]])
        self.failure("stains without a source", "water_stains", doc,
                     "draw a path on a vector layer named 'source'")
        doc, _ = scribbled()
        self.failure("tone with too few exposures", "tone", doc, "exposure", exposure="1")
        doc, _ = scribbled()
        self.failure("segment region out of range", "segment", doc, "expected a region from 0 "
                     "to 2", select_label=5)
        doc, _ = scribbled()
        self.failure("run on the scribbles layer", "recolor", doc, "not on 'scribbles'",
                     node=doc.nodeByName("scribbles"))
        doc, _ = scribbled()
        doc.setSelection(Selection())
        self.failure("empty selection", "recolor", doc, "selection does not cover any pixel")
        doc, _ = scribbled()
        assert doc.setColorSpace("GRAYA", "U8", "")
        doc.waitForDone()
        self.failure("grey document", "recolor", doc, "Convert Image Color Space")
        doc, _ = scribbled()
        self.failure("unknown parameter", "recolor", doc, "unknown parameter", strength=2)
        self.failure("unknown job", "sharpen", doc, "no Patina job 'sharpen'")


def menu_and_docker():
    """The Patina actions Krita knows, those in Tools > Patina (in the menu's order), and the
    docker's jobs."""
    app = Krita.instance()
    window = app.activeWindow()
    known = sorted(a.objectName() for a in app.actions() if a.objectName().startswith("patina_"))
    tools = next(a for a in window.qwindow().menuBar().actions() if a.objectName() == "tools")
    patina = next(a for a in tools.menu().actions() if a.objectName() == "patina")
    import patina_krita

    docker = patina_krita.docker(window)
    jobs = [docker.jobs.itemData(i) for i in range(docker.jobs.count())]
    fields = {}
    for name in jobs:
        docker.choose(name)
        fields[name] = sorted(docker.values())
    return {"actions": known, "menu": [a.objectName() for a in patina.menu().actions()],
            "docker_jobs": jobs, "docker_fields": fields}


def count_bridges():
    """Record every ``patina.hosts.server`` process Krita's Python starts from now on (the list)."""
    import subprocess

    started = []
    popen = subprocess.Popen

    class Counted(popen):
        def __init__(self, command, *args, **kwargs):
            if any("patina.hosts.server" in str(part) for part in command):
                started.append([str(part) for part in command[1:]])
            super().__init__(command, *args, **kwargs)

    subprocess.Popen = Counted
    return started


def main(config_path):
    with open(config_path) as f:
        config = json.load(f)
    runner = None
    harness = []
    bridges = count_bridges()
    try:
        runner = Runner(config["out"], config["mode"])
        for group in config["groups"]:
            try:
                getattr(runner, group)()
            except Exception:
                harness.append(f"{group}: {traceback.format_exc()}")
    except Exception:
        harness.append(traceback.format_exc())
    report = {"mode": runner.krita.mode() if runner else None, "harness": harness,
              "cases": runner.cases if runner else [], "bridges_started": bridges,
              **menu_and_docker()}
    with open(f"{config['out']}/report.json", "w") as f:
        json.dump(report, f, indent=1)
    os._exit(0)  # no "save changes?" dialogs, kritarc left as the test wrote it


def start():
    """Run the cases once Krita's first window exists (from the startup extension)."""
    config = os.environ.get("PATINA_KRITA_CASES")
    if config:
        Krita.instance().notifier().windowCreated.connect(
            lambda: QTimer.singleShot(500, lambda: main(config)))
