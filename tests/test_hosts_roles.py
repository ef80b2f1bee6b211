"""patina.hosts: job descriptions, parameter checks and the conventions, with a fake host."""

import re

import numpy as np
import pytest

from patina.hosts import (
    JOBS,
    ROLES,
    Input,
    Job,
    JobError,
    Raster,
    check_params,
    choices,
    collect,
    get_job,
    is_named,
    path_role,
    procedure_name,
    property_name,
)
from patina.hosts.jobs import IMAGE
from patina.hosts.run import RUNNERS, from_array, pack_file, to_array


class FakeHost:
    """A host holding arrays: what an adapter hands patina.hosts.collect.

    Its items (what a dialog would let the user choose) are names: a chosen layer or path
    is the one of that name, whatever the roles' names; ``"image"`` is the layer the job
    runs on.
    """

    def __init__(self, image, layers=None, region=None, paths=(), placed=(), files=None):
        self._image = from_array(image)
        self._layers = {k: from_array(v) for k, v in (layers or {}).items()}
        self._region = None if region is None else from_array(region)
        self._paths = list(paths)
        self._placed = [(name, from_array(pixels), offset) for name, pixels, offset in placed]
        self._files = files or {}

    def image(self) -> Raster:
        return self._image

    def layer(self, name, item=None):
        return self._layers.get(name if item is None else item)

    def region(self):
        return self._region

    def paths(self, item=None):
        return [p for p in self._paths if item is None or p[0] == item]

    def layers(self, prefix, item=None):
        return [p for p in self._placed
                if (is_named(p[0], prefix) if item is None else p[0] == item)]

    def unusable(self, item):
        return "the layer the job runs on" if item == "image" else ""

    def file(self, name):
        return self._files.get(name)


def test_every_job_is_described_completely():
    assert set(JOBS) == {"segment", "colorize", "recolor", "tone", "water_stains", "weather",
                         "deweather", "weathering_brush", "weathering_transfer",
                         "reflection_matte", "reflection_composite"}
    assert set(RUNNERS) == set(JOBS)
    names = [procedure_name(job) for job in JOBS.values()]
    assert names == ["patina-segment", "patina-colorize", "patina-recolor", "patina-tone",
                     "patina-reflection-matte", "patina-reflection-composite",
                     "patina-water-stains", "patina-weather", "patina-deweather",
                     "patina-weathering-brush", "patina-weathering-transfer"]
    for job in JOBS.values():
        assert job.inputs[0].role == "image" and job.label and job.help
        assert any(o.kind == "layer" and o.name.startswith("Patina ") for o in job.outputs)
        defaults = check_params(job, {})
        assert set(defaults) == {p.name for p in job.params}
        for param in job.params:
            # GObject property names: a letter, then letters, digits and dashes
            assert re.fullmatch(r"[a-z][a-z0-9-]*", property_name(param))
            assert param.label and param.help
    assert get_job("water-stains") is JOBS["water_stains"]
    with pytest.raises(KeyError, match="known: segment"):
        get_job("blur")


def test_check_params_converts_and_rejects():
    tone = JOBS["tone"]
    assert check_params(tone, {"exposure": "0.5; -1, 2", "seed": 4}) == \
        {"method": "deepprop", "exposure": [0.5, -1.0, 2.0], "seed": 4}
    assert check_params(tone, {"exposure": [1, 2]})["exposure"] == [1.0, 2.0]
    for bad, match in (({"exposure": "1, x"}, "numbers separated"),
                       ({"exposure": ""}, "at least one"),
                       ({"exposure": "11"}, "from -10 to 10"),
                       ({"seed": 1.5}, "whole number"),
                       ({"seed": True}, "a number"),
                       ({"gain": 1}, "unknown parameter")):
        with pytest.raises(JobError, match=match):
            check_params(tone, bad)
    stains = JOBS["water_stains"]
    with pytest.raises(JobError, match="Wall absorbency: expected a value from 0 to 1"):
        check_params(stains, {"absorptivity": 1.5})
    with pytest.raises(JobError, match="three values"):
        check_params(stains, {"color": [1, 0]})
    assert check_params(stains, {"color": (1, 0, 0.5)})["color"] == [1.0, 0.0, 0.5]
    segment = JOBS["segment"]
    with pytest.raises(JobError, match="one of deepprop, ip"):
        check_params(segment, {"method": "grabcut"})
    assert check_params(segment, {"method": "ip"})["method"] == "ip"


def test_path_roles():
    assert path_role("source") == "source"
    assert path_role("  Source 2") == "source"
    assert path_role("terminal-left") == "terminal"
    assert path_role("Mesh") == "mesh"
    assert path_role("outline") is None


def test_collect_reads_scribbles_region_and_paths():
    image = np.zeros((6, 8, 3), np.float32)
    strokes = np.zeros((6, 8, 4), np.float32)
    region = np.zeros((6, 8), np.float32)
    region[2:4] = 1
    host = FakeHost(image, {"scribbles": strokes}, region)
    request = collect("tone", host, {"exposure": "1, -1"})
    assert request.job == "tone" and request.params["exposure"] == [1.0, -1.0]
    assert set(request.rasters) == {"image", "scribbles", "region"}
    # segment has no region input: the selection is not read
    assert set(collect(JOBS["segment"], host).rasters) == {"image", "scribbles"}
    paths = [("source 1", [(0, 1), (5, 1)], [(0, 1), (5, 1)], False),
             ("source 2", [(1, 2), (4, 2), (4, 4)], [(1, 2), (4, 4)], True),
             ("terminal", [(0, 5), (7, 5)], [(0, 5), (7, 5)], False),
             ("outline", [(0, 0), (1, 1)], [(0, 0), (1, 1)], False),
             ("mesh", [(0, 0)] * 9, [(0, 0), (7, 0)], False),
             ("mesh b", [(0, 0)] * 9, [(7, 5), (0, 5)], False)]
    request = collect("water_stains", FakeHost(image, paths=paths))
    assert request.paths["source"] == [[[0.0, 1.0], [5.0, 1.0]],
                                       [[1.0, 2.0], [4.0, 2.0], [4.0, 4.0], [1.0, 2.0]]]
    assert request.paths["terminal"] == [[[0.0, 5.0], [7.0, 5.0]]]
    # the mesh is the anchors of every mesh stroke, in order
    assert request.paths["mesh"] == [[[0.0, 0.0], [7.0, 0.0], [7.0, 5.0], [0.0, 5.0]]]
    assert set(request.paths) == {"source", "terminal", "mesh"}


def test_collect_names_what_is_missing():
    image = np.zeros((4, 4, 3), np.float32)
    with pytest.raises(JobError, match="add a layer named 'scribbles'"):
        collect("segment", FakeHost(image))
    with pytest.raises(JobError, match="name it 'source'"):
        collect("water_stains", FakeHost(image, paths=[("terminal", [(0, 0), (3, 0)],
                                                        [(0, 0), (3, 0)], False)]))
    empty = FakeHost(image, {"scribbles": np.zeros((4, 4, 4), np.float32)},
                     np.zeros((4, 4), np.float32))
    with pytest.raises(JobError, match="selection does not cover any pixel"):
        collect("recolor", empty)
    with pytest.raises(JobError, match="Random seed: expected a value from 0"):
        collect("recolor", FakeHost(image, {"scribbles": np.zeros((4, 4, 4), np.float32)}),
                {"seed": -1})


NEW_ROLES = Job("roles", "Roles", "Every new role.", inputs=(
    IMAGE,
    Input("point_pair", "weathering", help="a path of two points"),
    Input("mask_layer", "brush", required=False, help="a brush mask"),
    Input("layers_by_prefix", "object", help="object layers"),
    Input("file", "matte", required=False, help="a matte")))


def test_new_roles_collect_and_convert():
    image = np.zeros((6, 8, 3), np.float32)
    brush = np.zeros((6, 8, 4), np.float32)
    brush[1:3, 2:5] = (0, 0, 0, 0.75)  # black paint on transparency: its coverage
    objects = [("Object 1", np.ones((2, 3, 4), np.float32), (-1, 4)),
               ("object-b", np.full((4, 4, 4), 0.5, np.float32), (5, 0)),
               ("background", np.ones((6, 8, 4), np.float32), (0, 0))]
    matte = pack_file({"alpha": np.eye(3, dtype=np.float32)})
    paths = [("Weathering", [(0, 0), (7, 5)], [(1.0, 2.0), (6.5, 4.0)], False),
             ("source", [(0, 0), (7, 0)], [(0, 0), (7, 0)], False)]
    host = FakeHost(image, {"brush": brush}, paths=paths, placed=objects,
                    files={"matte": matte})
    request = collect(NEW_ROLES, host)
    assert request.values["weathering"] == [[1.0, 2.0], [6.5, 4.0]]
    assert request.values["object"] == [{"name": "Object 1", "offset": [-1, 4]},
                                        {"name": "object-b", "offset": [5, 0]}]
    assert set(request.rasters) == {"image", "brush", "object/0", "object/1"}
    assert request.files == {"matte": matte}
    arrays = {k: to_array(r) for k, r in request.rasters.items()}
    values = {i.key: ROLES[i.role].convert(i, request, arrays) for i in NEW_ROLES.inputs}
    np.testing.assert_array_equal(values["weathering"], [[1.0, 2.0], [6.5, 4.0]])
    mask = values["brush"]
    assert mask.shape == (6, 8) and mask[1, 2] == 0.75 and mask.sum() == 0.75 * 6
    (a, b) = values["object"]
    assert (a.name, a.offset, a.pixels.shape) == ("Object 1", (-1, 4), (2, 3, 4))
    assert (b.name, b.offset) == ("object-b", (5, 0)) and np.all(b.pixels == 0.5)
    np.testing.assert_array_equal(values["matte"]["alpha"], np.eye(3))
    # an opaque grey layer is read by its value
    grey = np.ones((6, 8, 4), np.float32)
    grey[..., :3] = 0.25
    request = collect(NEW_ROLES, FakeHost(image, {"brush": grey}, paths=paths, placed=objects))
    arrays = {k: to_array(r) for k, r in request.rasters.items()}
    np.testing.assert_allclose(ROLES["mask_layer"].convert(NEW_ROLES.inputs[2], request, arrays),
                               0.25, rtol=1e-6)
    # optional inputs that are not there: absent from the request, None for the runner
    request = collect(NEW_ROLES, FakeHost(image, paths=paths, placed=objects))
    assert "brush" not in request.rasters and "matte" not in request.files
    assert ROLES["file"].convert(NEW_ROLES.inputs[4], request, {}) is None
    assert ROLES["mask_layer"].convert(NEW_ROLES.inputs[2], request, {}) is None


def test_new_roles_name_what_is_missing():
    image = np.zeros((6, 8, 3), np.float32)
    objects = [("object", np.ones((2, 2, 4), np.float32), (0, 0))]
    with pytest.raises(JobError, match="draw a path of two points and name it 'weathering'"):
        collect(NEW_ROLES, FakeHost(image, placed=objects))
    three = [("weathering", [(0, 0), (1, 1)], [(0, 0), (1, 1), (2, 2)], False)]
    with pytest.raises(JobError, match=r"'weathering' must have exactly two points.*has 3"):
        collect(NEW_ROLES, FakeHost(image, paths=three, placed=objects))
    two = [("weathering", [(0, 0), (1, 1)], [(0, 0), (1, 1)], False)]
    with pytest.raises(JobError, match="whose name starts with 'object'"):
        collect(NEW_ROLES, FakeHost(image, paths=two))
    needs = Job("needs", "Needs", "", inputs=(IMAGE, Input("mask_layer", "brush", help="a mask"),
                                             Input("file", "matte", help="a matte")))
    with pytest.raises(JobError, match=r"add a layer named 'brush'.* Also, Needs needs a matte"):
        collect(needs, FakeHost(image))  # both missing inputs in the one message
    with pytest.raises(JobError, match="Needs needs a matte: run the job that makes it"):
        collect(needs, FakeHost(image, {"brush": np.ones((6, 8, 4), np.float32)}))
    odd = Job("odd", "Odd", "", inputs=(IMAGE, Input("sound")))
    with pytest.raises(JobError, match="does not know the input role 'sound'"):
        collect(odd, FakeHost(image))


def test_every_choice_is_an_argument_of_its_own():
    """A dialog argument per layer and path a job reads by name: a property name of its own
    (not a parameter's), in the retoucher's words, saying what empty means."""
    for job in JOBS.values():
        found = choices(job)
        names = [c.name for c in found] + [p.name for p in job.params]
        assert len(set(names)) == len(names), job.name
        for choice in found:
            assert re.fullmatch(r"[a-z][a-z0-9-]*", property_name(choice))
            assert choice.kind in ("layer", "path") and choice.label.endswith(choice.kind)
            assert choice.empty_label.startswith(f"{choice.label} (empty: the ")
    assert [c.empty_label for c in choices(JOBS["segment"])] == [
        "Strokes layer (empty: the layer named scribbles)"]
    assert [(c.name, c.path_role) for c in choices(JOBS["water_stains"])] == [
        ("source_path", "source"), ("terminal_path", "terminal"), ("mesh_path", "mesh")]
    assert choices(JOBS["water_stains"])[0].empty_label == \
        "Source path (empty: the paths named source...)"
    assert [c.name for c in choices(JOBS["weathering_transfer"])] == [
        "exemplar_layer", "exemplar_path", "weathering_path"]
    assert [c.name for c in choices(JOBS["weathering_brush"])] == [
        "weathering_path", "brush_layer"]
    assert [c.name for c in choices(JOBS["reflection_composite"])] == [
        "object_layer", "contact_path"]


def test_a_chosen_layer_is_read_whatever_its_name():
    image = np.zeros((6, 8, 3), np.float32)
    named, other = np.zeros((6, 8, 4), np.float32), np.ones((6, 8, 4), np.float32)
    host = FakeHost(image, {"scribbles": named, "my strokes": other})
    chosen = collect("segment", host, chosen={"scribbles_layer": "my strokes"})
    np.testing.assert_array_equal(to_array(chosen.rasters["scribbles"]), other)
    # empty (None, or not given): the layer named scribbles, as before
    for empty in ({"scribbles_layer": None}, {}, None):
        request = collect("segment", host, chosen=empty)
        np.testing.assert_array_equal(to_array(request.rasters["scribbles"]), named)
    # no layer named scribbles: a chosen one serves
    lone = FakeHost(image, {"my strokes": other})
    assert "scribbles" in collect("segment", lone, chosen={"scribbles_layer": "my strokes"}).rasters
    objects = [("object 1", np.ones((2, 2, 4), np.float32), (0, 0)),
               ("tree", np.ones((3, 3, 4), np.float32), (1, 1))]
    brushed = FakeHost(image, {"mask": np.ones((6, 8, 4), np.float32)}, placed=objects,
                       paths=[("weathering", [(0, 0), (1, 1)], [(0, 0), (1, 1)], False)])
    request = collect(NEW_ROLES, brushed, chosen={"brush_layer": "mask", "object_layer": "tree"})
    assert "brush" in request.rasters
    assert request.values["object"] == [{"name": "tree", "offset": [1, 1]}]


def test_a_chosen_path_replaces_the_named_ones_of_its_role():
    image = np.zeros((6, 8, 3), np.float32)
    paths = [("source 1", [(0, 1), (5, 1)], [(0, 1), (5, 1)], False),
             ("source 2", [(1, 2), (4, 2)], [(1, 2), (4, 2)], False),
             ("drip", [(2, 0), (2, 3)], [(2, 0), (2, 3)], False),
             ("terminal", [(0, 5), (7, 5)], [(0, 5), (7, 5)], False),
             ("two", [(0, 0), (7, 5)], [(1.0, 2.0), (6.5, 4.0)], False),
             ("weathering", [(0, 0), (1, 1)], [(0.0, 0.0), (1.0, 1.0)], False)]
    host = FakeHost(image, paths=paths)
    request = collect("water_stains", host, chosen={"source_path": "drip"})
    assert request.paths["source"] == [[[2.0, 0.0], [2.0, 3.0]]]
    assert request.paths["terminal"] == [[[0.0, 5.0], [7.0, 5.0]]]  # by name, as before
    assert len(collect("water_stains", host).paths["source"]) == 2
    region = np.ones((6, 8, 1), np.float32)
    picked = collect("weather", FakeHost(image, region=region, paths=paths),
                     chosen={"weathering_path": "two"})
    assert picked.values["weathering"] == [[1.0, 2.0], [6.5, 4.0]]
    named = collect("weather", FakeHost(image, region=region, paths=paths))
    assert named.values["weathering"] == [[0.0, 0.0], [1.0, 1.0]]


def test_a_wrong_choice_is_named_before_anything_runs():
    image = np.zeros((6, 8, 3), np.float32)
    host = FakeHost(image, {"scribbles": np.zeros((6, 8, 4), np.float32)})
    with pytest.raises(JobError, match=r"^Segment by Scribbles: the strokes layer chosen is the "
                                       r"layer the job runs on; choose another layer, or none "
                                       r"for the layer named scribbles\.$"):
        collect("segment", host, chosen={"scribbles_layer": "image"})
    with pytest.raises(JobError, match="nothing to choose called brush_layer"):
        collect("segment", host, chosen={"brush_layer": "scribbles"})
    three = [("line", [(0, 0), (2, 2)], [(0, 0), (1, 1), (2, 2)], False),
             ("dot", [(3, 3)], [(3, 3)], False)]
    region = np.ones((6, 8, 1), np.float32)
    with pytest.raises(JobError, match=r"^Weather: the weathering path chosen must have exactly "
                                       r"two points \(.*\); it has 3\.$"):
        collect("weather", FakeHost(image, region=region, paths=three),
                chosen={"weathering_path": "line"})
    # every problem in the one message: a one-point source path and a missing mesh is fine
    with pytest.raises(JobError, match=r"the source path chosen has no line of two points.*"
                                       r"Also, .*the terminal path chosen has no line"):
        collect("water_stains", FakeHost(image, paths=three),
                chosen={"source_path": "dot", "terminal_path": "nothing"})
