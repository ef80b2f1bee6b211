"""The Krita adapter's read-run-write path over a mock ``krita`` module (no Krita needed).

The real Krita runs the same cases in ``tests/hosts/test_krita.py``; here the
mock (``tests/krita_mock/krita.py``) stands in for libkis so every machine
checks the translation: pixels in each depth, the selection, vector shapes to
pixels, results as new layers above the source, errors leaving the document.
"""

import importlib.util
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import patina
from patina.samples import load_sample

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "krita_mock"))
import krita  # noqa: E402  (the mock)


def _adapter():
    spec = importlib.util.spec_from_file_location(
        "patina_krita_adapter", ROOT / "plugins" / "krita" / "patina_krita" / "adapter.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


adapter = _adapter()
W, H = 40, 28
STROKES = [(4, 3, 10, 3, (0.9, 0.1, 0.1)), (24, 18, 9, 4, (0.1, 0.2, 0.9))]


def rgba_of(rgb):
    return np.concatenate([rgb, np.ones((*rgb.shape[:2], 1))], axis=2)


def make_doc(depth="U8", profile="", res=72.0, strokes=True):
    """A document with a ``photo`` layer (the sample, 8-bit exact) and a ``scribbles`` layer."""
    doc = krita.Krita.instance().createDocument(W, H, "t", "RGBA", "U8", "", res)
    photo = doc.rootNode().childNodes()[0]
    photo.setName("photo")
    rgb = np.round(load_sample("lighthouse")[::8, ::8][:H, :W, :3] * 255) / 255
    photo.setPixelData(krita._encode(rgba_of(rgb), photo.space), 0, 0, W, H)
    if strokes:
        marks = np.zeros((H, W, 4))
        for x, y, w, h, color in STROKES:
            marks[y:y + h, x:x + w] = (*color, 1)
        layer = doc.createNode("scribbles", "paintlayer")
        layer.setPixelData(krita._encode(np.round(marks * 255) / 255, layer.space), 0, 0, W, H)
        doc.rootNode().addChildNode(layer, photo)
    if depth != "U8" or profile:
        doc.setColorSpace("RGBA", depth, profile or krita.LINEAR)
    doc.history.clear()
    return doc, doc.nodeByName("photo")


def stored(node):
    return krita._decode(node.data, node.space, (H, W))


@pytest.mark.parametrize(("depth", "profile"), [("U8", ""), ("U16", ""), ("F16", ""),
                                                ("F32", ""), ("U16", krita.SRGB),
                                                ("F32", krita.SRGB)])
def test_recolor_in_every_depth_equals_the_core(depth, profile):
    doc, photo = make_doc(depth, profile)
    before = photo.data
    source, marks = stored(photo), stored(doc.nodeByName("scribbles"))
    (new,) = adapter.run("recolor", doc, node=photo, method="ip", seed=2)
    assert [n.name() for n in doc.rootNode().childNodes()] == \
        ["photo", "Patina recolored", "scribbles"]
    assert doc.history == [("add", new)]                 # one step; the source untouched
    assert photo.data == before and new.space == doc.space
    want = patina.recolor(source.astype(np.float32), marks.astype(np.float32), method="ip",
                          seed=2)
    step = {"U8": 1 / 255, "U16": 1e-4, "F16": 2e-3, "F32": 1e-5}[depth]
    assert np.abs(stored(new) - want).max() <= step + 1e-6
    assert [d for d in krita.Krita.instance().documents() if not d.closed] == \
        krita.Krita.instance().documents()              # scratch documents closed


def test_segment_sets_the_selection_and_adds_the_label_layer():
    doc, photo = make_doc()
    source, marks = stored(photo), stored(doc.nodeByName("scribbles"))
    (new,) = adapter.run("segment", doc, node=photo, method="ip", select_label=1, seed=2)
    seg = patina.segment(source[..., :3].astype(np.float32), marks.astype(np.float32),
                         method="ip", seed=2)
    assert new.name() == "Patina regions"
    assert np.abs(stored(new)[..., :3] - seg.label_image()[..., :3]).max() <= 1 / 255
    mask = np.frombuffer(doc.selection().pixelData(0, 0, W, H), np.uint8).reshape(H, W)
    assert np.abs(mask / 255 - seg.mask(1)).max() <= 0.5 / 255 + 1e-6
    assert mask.min() == 0 and mask.max() == 255


def test_tone_stays_inside_the_selection():
    doc, photo = make_doc()
    selection = krita.new_selection(doc)
    selection.select(8, 6, 20, 12, 255)
    doc.setSelection(selection)
    (new,) = adapter.run("tone", doc, node=photo, method="ip", exposure="1, -1", seed=2)
    outside = np.ones((H, W), bool)
    outside[6:18, 8:28] = False
    assert np.abs(stored(new) - stored(photo))[outside].max() <= 1 / 255
    assert np.abs(stored(new) - stored(photo))[~outside].max() > 0.05


def test_vector_shapes_become_pixel_polylines():
    """Points (1/72 in) at 144 ppi, a shape's own transform and its layer's offset."""
    doc, photo = make_doc(res=144.0, strokes=False)
    lines = doc.createVectorLayer("source 1")
    # a line from (2, 1.5) to (17, 1.5) pt, moved by its own transform and the layer's
    lines.add_path("path0", "M 0 0 L 15 0", own=krita.QTransform(dx=1.0, dy=0.5),
                   parents=krita.QTransform(dx=1.0, dy=1.0))
    doc.rootNode().addChildNode(lines, photo)
    host = adapter.KritaHost(doc, photo)
    ((name, line, anchors, closed),) = host.paths()
    assert name == "source 1" and not closed
    assert np.allclose(line, [[4, 3], [34, 3]]) and np.allclose(anchors, line)
    before = stored(photo)
    (new,) = adapter.run("water_stains", doc, node=photo, water_amount=60.0, seed=1)
    want = patina.water_stains(before.astype(np.float32), [np.array([[4.0, 3], [34, 3]])],
                               water_amount=60.0, seed=1).layer
    assert np.abs(stored(new) - want).max() <= 1 / 255
    output = adapter.hosts.get_job("water_stains").output("Patina water stains")
    assert new.blendingMode() == output.blend and new.opacity() == round(255 * output.opacity)


@pytest.mark.parametrize(("change", "message"), [
    ("no scribbles", "add a layer named 'scribbles'"),
    ("grey", "Convert Image Color Space"),
    ("no source", "draw a path on a vector layer named 'source'"),  # Krita's words
    ("on scribbles", "not on 'scribbles'"),
    ("empty selection", "selection does not cover any pixel"),
])
def test_bad_inputs_raise_the_message_and_change_nothing(change, message):
    doc, photo = make_doc(strokes=change != "no scribbles")
    job, node = ("water_stains" if change == "no source" else "recolor"), photo
    if change == "grey":
        doc.setColorSpace("GRAYA", "U8", krita.SRGB)
    elif change == "on scribbles":
        node = doc.nodeByName("scribbles")
    elif change == "empty selection":
        doc.setSelection(krita.new_selection(doc))
    doc.history.clear()
    layers = [(n.name(), n.data) for n in doc.rootNode().childNodes()]
    with pytest.raises(adapter.hosts.JobError, match=message):
        adapter.run(job, doc, node=node)
    assert doc.history == []
    assert [(n.name(), n.data) for n in doc.rootNode().childNodes()] == layers


def test_run_needs_a_document_and_a_layer():
    with pytest.raises(adapter.hosts.JobError, match="open an image first"):
        adapter.run("recolor")
    doc, _ = make_doc()
    with pytest.raises(adapter.hosts.JobError, match="select the photograph's layer"):
        adapter.run("recolor", doc)  # no active layer without a view
    with pytest.raises(adapter.hosts.JobError, match="no Patina job 'blur'"):
        adapter.run("blur", doc)


def test_layers_by_prefix_and_files_kept_as_annotations():
    doc, photo = make_doc(strokes=False)
    piece = doc.createNode("object 1", "paintlayer")
    pixels = np.zeros((H, W, 4))
    pixels[5:9, 10:16] = (0.2, 0.4, 0.6, 1.0)
    piece.setPixelData(krita._encode(pixels, piece.space), 0, 0, W, H)
    doc.rootNode().addChildNode(piece, photo)
    host = adapter.KritaHost(doc, photo)
    ((name, raster, offset),) = host.layers("object")
    assert name == "object 1" and offset == (10, 5) and raster.shape == (4, 6, 4)
    values = np.frombuffer(raster.data, np.uint8).reshape(4, 6, 4)
    assert np.array_equal(values[0, 0], [51, 102, 153, 255])  # RGBA, from Krita's BGRA
    assert host.layers("brush") == [] and host.file("weathering") is None
    doc.setAnnotation("patina-weathering", "", b"\x93NUMPY")
    assert host.file("weathering") == b"\x93NUMPY"
    assert adapter.session_key(doc, photo) == adapter.session_key(doc, doc.nodeByName("photo"))


@pytest.fixture
def bridge_mode(tmp_path, monkeypatch):
    """The adapter as in an official Krita (no core in its Python): jobs and shapes go to a
    kept bridge of this Python, started afresh for the test; the processes it starts."""
    from patina.hosts import remote

    adapter.hosts.write_config(tmp_path, sys.executable, patina.__version__)
    monkeypatch.setattr(adapter, "HERE", str(tmp_path))
    monkeypatch.setattr(adapter, "run_job", None)
    monkeypatch.setattr(remote, "_BRIDGES", {})
    started = []
    popen = remote.subprocess.Popen

    def counted(command, **options):
        started.append(command)
        return popen(command, **options)

    monkeypatch.setattr(remote.subprocess, "Popen", counted)
    yield started
    remote.close_bridges()


def stains_doc():
    doc, photo = make_doc(res=144.0, strokes=False)
    lines = doc.createVectorLayer("source 1")
    lines.add_path("path0", "M 2 1.5 L 17 1.5")
    doc.rootNode().addChildNode(lines, photo)
    return doc, photo


def test_bridge_mode_reads_the_shapes_in_the_kept_bridge(bridge_mode):
    """Issue 8: the shapes' SVG is parsed by the one kept ``--serve`` process that runs the
    jobs (no short-lived Python per job); the results equal the in-process ones, and a shape
    the core refuses gives its message and leaves that process for the next job."""
    doc, photo = stains_doc()
    want = patina.water_stains(stored(photo).astype(np.float32),
                               [np.array([[4.0, 3], [34, 3]])], water_amount=60.0, seed=1).layer
    for _ in range(2):
        (new,) = adapter.run("water_stains", doc, node=photo, water_amount=60.0, seed=1)
        assert np.abs(stored(new) - want).max() <= 1 / 255
    assert bridge_mode == [[sys.executable, "-m", "patina.hosts.server", "--serve"]]
    bad = doc.createVectorLayer("terminal")
    bad.add_path("path1", "M 0 10 L 1e400 10")
    doc.rootNode().addChildNode(bad, photo)
    doc.history.clear()
    with pytest.raises(adapter.hosts.JobError, match="vector shape Patina cannot read"):
        adapter.run("water_stains", doc, node=photo, water_amount=60.0, seed=1)
    assert doc.history == []
    bad.remove()
    (new,) = adapter.run("water_stains", doc, node=photo, water_amount=60.0, seed=1)
    assert np.abs(stored(new) - want).max() <= 1 / 255
    assert len(bridge_mode) == 1


def test_prepare_starts_the_bridge_that_then_runs_the_job(bridge_mode):
    """The menu's entries call prepare(): in bridge mode it starts the kept bridge (which
    loads the methods while the user sets the parameters), and the job then runs in that
    same process."""
    adapter.prepare()
    assert bridge_mode == [[sys.executable, "-m", "patina.hosts.server", "--serve"]]
    doc, photo = stains_doc()
    adapter.run("water_stains", doc, node=photo, water_amount=20.0, seed=1)
    assert len(bridge_mode) == 1


def test_prepare_in_process_loads_the_methods_once(monkeypatch):
    from patina.hosts import run

    calls = []
    monkeypatch.setattr(run, "warm", lambda: calls.append("warm"))
    monkeypatch.setattr(adapter, "_WARM_UP", [])
    adapter.prepare()
    adapter.prepare()
    (thread,) = adapter._WARM_UP
    thread.join(60)
    assert calls == ["warm"]


def test_warm_loads_the_methods_in_a_fresh_process():
    import subprocess

    code = ("import sys; from patina.hosts.run import warm; warm(); "
            "print(all(m in sys.modules for m in ('torch', 'patina.propagation', "
            "'patina.stains', 'patina.weathering', 'patina.reflection')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == "True", out.stderr


def test_warm_up_failure_is_one_line_on_stderr(monkeypatch, capsys):
    from patina.hosts import run

    def broken():
        raise ImportError("no torch here")

    monkeypatch.setattr(run, "warm", broken)
    run.warm_in_background().join(10)
    assert capsys.readouterr().err == ("patina: loading the methods failed: ImportError: "
                                       "no torch here\n")


@pytest.mark.parametrize("mode", ["in-process", "bridge"])
def test_preview_is_the_cores_and_leaves_the_document(mode, request):
    """The docker's pane (issue 22 point 3): the core's preview of the same request, in
    both modes, with the document and its undo history untouched."""
    if mode == "bridge":
        request.getfixturevalue("bridge_mode")
    doc, photo = stains_doc()
    doc.history.clear()
    before = [n.name() for n in doc.rootNode().childNodes()]
    shown, digest = adapter.preview("water_stains", doc, node=photo, side=20,
                                    water_amount=60.0)
    # what it read, as the docker's watch sees it (no second reading to compare with)
    assert digest == adapter.inputs_fingerprint("water_stains", doc, node=photo,
                                                water_amount=60.0)
    line = (np.array([[4.0, 3.0], [34.0, 3.0]]) + 0.5) * 0.5 - 0.5  # 144 ppi; halved
    small = cv2.resize(stored(photo)[:, :, :3].astype(np.float32), (20, 14),
                       interpolation=cv2.INTER_AREA)
    want = patina.water_stains(small, [line], water_amount=60.0, seed=0).composite
    got = np.frombuffer(shown.data, np.uint8).reshape(shown.shape)
    assert shown.shape == (14, 20, 3)
    assert np.abs(got.astype(int) - np.rint(np.clip(want, 0, 1) * 255)).max() <= 1
    assert [n.name() for n in doc.rootNode().childNodes()] == before and doc.history == []
    other, node = make_doc()
    with pytest.raises(adapter.hosts.JobError, match="has no preview"):
        adapter.preview("segment", other, node=node, side=20)


def test_the_inputs_fingerprint_follows_the_canvas():
    """What the docker watches to preview again without a field changing: the same document
    gives the same digest; a new source line or paint on the photograph changes it."""
    doc, photo = stains_doc()
    first = adapter.inputs_fingerprint("water_stains", doc, node=photo, water_amount=60.0)
    assert adapter.inputs_fingerprint("water_stains", doc, node=photo,
                                      water_amount=60.0) == first
    more = doc.createVectorLayer("source 2")
    more.add_path("path0", "M 2 8 L 17 8")
    doc.rootNode().addChildNode(more, photo)
    second = adapter.inputs_fingerprint("water_stains", doc, node=photo, water_amount=60.0)
    assert second != first
    pixels = np.round(stored(photo) * 255) / 255
    pixels[5:9, 5:9, :3] = 0
    photo.setPixelData(krita._encode(pixels, photo.space), 0, 0, W, H)
    assert adapter.inputs_fingerprint("water_stains", doc, node=photo,
                                      water_amount=60.0) != second


def test_a_glance_sees_a_new_shape_and_paint():
    """The docker's cue to read the document again (adapter.glance, every 100 ms): the
    same document glances the same; a new vector shape and paint on the photograph each
    change it."""
    doc, photo = stains_doc()
    first = adapter.glance(doc)
    assert adapter.glance(doc) == first
    more = doc.createVectorLayer("source 2")
    more.add_path("path0", "M 2 8 L 17 8")
    doc.rootNode().addChildNode(more, photo)
    second = adapter.glance(doc)
    assert second != first
    pixels = np.round(stored(photo) * 255) / 255
    pixels[4:12, 4:12, :3] = 0
    photo.setPixelData(krita._encode(pixels, photo.space), 0, 0, W, H)
    assert adapter.glance(doc) != second


def weathering_doc():
    """The gear sample's 40 x 28 crop, a selection and a vector layer 'weathering'."""
    doc, photo = make_doc(strokes=False)
    gear = np.round(load_sample("wool_mill_machine")[190:350:4, 5:165:4][:H, :W, :3] * 255)
    photo.setPixelData(krita._encode(rgba_of(gear / 255), photo.space), 0, 0, W, H)
    points = doc.createVectorLayer("weathering")
    points.add_path("path0", "M 9.5 14 L 18 12")  # 72 ppi: points are pixels
    doc.rootNode().addChildNode(points, photo)
    selection = krita.new_selection(doc)
    selection.select(2, 2, 36, 24, 255)
    doc.setSelection(selection)
    doc.history.clear()
    region = np.zeros((H, W), np.float32)
    region[2:26, 2:38] = 1
    return doc, photo, region


@pytest.mark.parametrize("mode", ["in-process", "bridge"])
def test_weather_reads_the_point_pair_from_a_vector_layer(mode, request):
    if mode == "bridge":
        request.getfixturevalue("bridge_mode")
    doc, photo, region = weathering_doc()
    before = photo.data
    (new,) = adapter.run("weather", doc, node=photo, amount=0.8, seed=3)
    want = patina.weather(stored(photo).astype(np.float32), region, (9.5, 14), (18, 12),
                          amount=0.8, seed=3).image
    assert doc.history == [("add", new)] and photo.data == before
    assert np.abs(stored(new) - want).max() <= 1 / 255
    assert np.abs(stored(new) - stored(photo)).max() > 0.05  # it did weather


def test_several_layers_go_in_as_one_group_one_undo_step():
    """Reflection Matte's three layers: a group named after the job, filled before it is
    inserted above the source (one undo step); the file kept as an annotation."""
    from patina.hosts.run import from_array

    doc, photo = make_doc(strokes=False)
    job = adapter.hosts.get_job("reflection_matte")
    layers = [(output.name, from_array(np.full((H, W, 4), 0.25 * (i + 1), np.float32)))
              for i, output in enumerate(o for o in job.outputs if o.kind == "layer")]
    result = adapter.hosts.Result(layers, None, {"reflection matte": b"\x93NUMPY"})
    added = adapter.apply(doc, photo, job, result)
    (group,) = [n for n in doc.rootNode().childNodes() if n.type() == "grouplayer"]
    assert doc.history == [("add", group)]
    assert [n.name() for n in doc.rootNode().childNodes()] == ["photo",
                                                               "Patina Reflection Matte"]
    assert group.childNodes() == added
    assert [n.name() for n in added] == [name for name, _ in layers]
    assert [stored(n)[0, 0, 0] for n in added] == pytest.approx([0.25, 0.5, 0.75], abs=1 / 255)
    assert doc.annotation("patina-reflection matte") == b"\x93NUMPY"


def _paint_layer(doc, name, strokes, below=None):
    """A paint layer ``name`` with rectangles ``(x, y, w, h, colour)``, above ``below``."""
    marks = np.zeros((H, W, 4))
    for x, y, w, h, color in strokes:
        marks[y:y + h, x:x + w] = (*color, 1)
    layer = doc.createNode(name, "paintlayer")
    layer.setPixelData(krita._encode(np.round(marks * 255) / 255, layer.space), 0, 0, W, H)
    doc.rootNode().addChildNode(layer, below)
    return layer


def test_a_chosen_layer_is_used_and_none_is_the_named_one():
    doc, photo = make_doc()
    other = _paint_layer(doc, "my strokes", [(2, 2, 12, 3, (0.1, 0.8, 0.1)),
                                             (20, 20, 12, 4, (0.9, 0.9, 0.1))], photo)
    source = stored(photo)[..., :3].astype(np.float32)
    for strokes, chosen in ((doc.nodeByName("scribbles"), {}),
                            (doc.nodeByName("scribbles"), {"scribbles_layer": None}),
                            (other, {"scribbles_layer": other})):
        (new,) = adapter.run("segment", doc, node=photo, method="ip", seed=2, **chosen)
        want = patina.segment(source, stored(strokes).astype(np.float32), method="ip",
                              seed=2).label_image()
        assert np.abs(stored(new)[..., :3] - want[..., :3]).max() <= 1 / 255, chosen
        new.remove()
    with pytest.raises(adapter.hosts.JobError, match="the strokes layer chosen is the layer "
                                                     "the job runs on"):
        adapter.run("segment", doc, node=photo, scribbles_layer=photo)


def test_a_chosen_shape_or_vector_layer_is_the_only_path_of_its_role():
    doc, photo = make_doc(strokes=False)
    named = doc.createVectorLayer("source 1")
    named.add_path("path0", "M 4 3 L 34 3")
    lines = doc.createVectorLayer("lines")
    lines.add_path("drip", "M 10 6 L 30 8")
    lines.add_path("other", "M 2 20 L 38 20")
    for layer in (named, lines):
        doc.rootNode().addChildNode(layer, photo)
    source = stored(photo).astype(np.float32)
    drip = lines.shapes()[0]
    for chosen, want_lines in (({}, [[[4, 3], [34, 3]]]),
                               ({"source_path": drip}, [[[10, 6], [30, 8]]]),
                               ({"source_path": lines}, [[[10, 6], [30, 8]], [[2, 20], [38, 20]]])):
        (new,) = adapter.run("water_stains", doc, node=photo, water_amount=60.0, seed=1, **chosen)
        want = patina.water_stains(source, [np.array(line, float) for line in want_lines],
                                   water_amount=60.0, seed=1).layer
        assert np.abs(stored(new) - want).max() <= 1 / 255, chosen
        new.remove()


def test_the_docker_offers_the_documents_layers_and_paths():
    """What the docker's combo boxes list (bottom first), which they show chosen at first
    (the one named like the role, where by name reads one), and the items their keys find."""
    doc, photo, _ = weathering_doc()
    _paint_layer(doc, "my strokes", [(2, 2, 5, 5, (0.1, 0.8, 0.1))], photo)
    lines = doc.createVectorLayer("lines")
    lines.add_path("drip", "M 10 6 L 30 8")
    doc.rootNode().addChildNode(lines, photo)
    choices = {c.name: c for job in ("segment", "weather", "water_stains")
               for c in adapter.hosts.choices(adapter.hosts.get_job(job))}
    layers = adapter.choice_items(doc, choices["scribbles_layer"])
    names = [n.name() for n in doc.rootNode().childNodes() if n.type() == "paintlayer"]
    assert [label for label, _ in layers] == names and "my strokes" in names
    paths = adapter.choice_items(doc, choices["weathering_path"])
    vector = [n for n in doc.rootNode().childNodes() if n.type() == "vectorlayer"]
    assert [label for label, _ in paths] == [
        label for n in vector for label in (n.name(), f"{n.name()} / {n.shapes()[0].name()}")]
    items = [adapter.chosen_item(doc, key) for _, key in paths]
    assert items == [item for n in vector for item in (n, n.shapes()[0])]
    weathering = doc.nodeByName("weathering")
    assert adapter.named_key(doc, choices["weathering_path"]) == \
        weathering.uniqueId().toString()
    assert adapter.named_key(doc, choices["scribbles_layer"]) == adapter.BY_NAME  # none here
    strokes = _paint_layer(doc, " Scribbles", [(2, 2, 5, 5, (0.9, 0.1, 0.1))], photo)
    assert adapter.named_key(doc, choices["scribbles_layer"]) == strokes.uniqueId().toString()
    assert adapter.named_key(doc, choices["source_path"]) == adapter.BY_NAME  # reads several
    assert adapter.chosen_item(doc, adapter.BY_NAME) is None
    assert adapter.chosen_item(doc, "gone") is None
