"""Previews (issue 22 point 3): a job's result over the image at the dialogs' pane size."""

import sys

import cv2
import numpy as np
import pytest

import patina
from patina.hosts import JOBS, Bridge, JobError, Request, run_job
from patina.hosts.run import composite, from_array, to_array
from patina.samples import load_sample

SOURCE = {"source": [[[20.0, 12.0], [300.0, 16.0]]]}


def _wall(size=(320, 240)):
    return cv2.resize(load_sample("cement_blocks"), size, interpolation=cv2.INTER_AREA)


def _shown(raster):
    return np.frombuffer(raster.data, np.uint8).reshape(raster.shape)


def test_a_reduced_preview_is_the_stains_of_the_reduced_wall():
    wall = _wall()
    request = Request("water_stains", {"water_amount": 300.0}, {"image": from_array(wall)},
                      SOURCE, preview=160)
    (name, raster), = run_job(request).layers
    assert name == "preview" and raster.shape == (120, 160, 3) and raster.dtype == "|u1"
    # The same as the water on the wall at that size, its paths scaled with it.
    small = cv2.resize(wall, (160, 120), interpolation=cv2.INTER_AREA)
    line = (np.array(SOURCE["source"][0]) + 0.5) * 0.5 - 0.5
    stains = patina.water_stains(small, [line], water_amount=300.0, seed=0)
    want = np.rint(np.clip(stains.composite, 0, 1) * 255)  # the core's own composite
    assert np.abs(_shown(raster).astype(int) - want).max() <= 1


def test_a_session_preview_is_the_full_result_reduced():
    gear = cv2.resize(load_sample("wool_mill_machine")[..., :3], (320, 240),
                      interpolation=cv2.INTER_AREA)
    region = np.zeros(gear.shape[:2], np.float32)
    region[20:220, 40:280] = 1
    request = Request("weather", {"amount": 0.7},
                      {"image": from_array(gear), "region": from_array(region)},
                      values={"weathering": [[90.0, 80.0], [170.0, 120.0]]}, document="d")
    full = run_job(request)
    layers = [(n, to_array(r)) for n, r in full.layers]
    want = cv2.resize(composite(JOBS["weather"], gear, layers), (200, 150),
                      interpolation=cv2.INTER_AREA)
    request.preview = 200
    shown = _shown(run_job(request).layers[0][1])
    assert np.abs(shown.astype(int) - np.rint(want * 255)).max() <= 1
    assert np.abs(shown.astype(int) - np.rint(cv2.resize(
        gear, (200, 150), interpolation=cv2.INTER_AREA) * 255)).mean() > 2  # it weathered


def test_composite_follows_the_outputs_blend_and_opacity():
    base = np.full((2, 2, 3), 0.8, np.float32)
    layer = np.concatenate([np.full((2, 2, 3), 0.5, np.float32),
                            np.array([[1, 0], [0.5, 1]], np.float32)[:, :, None]], axis=2)
    out = composite(JOBS["water_stains"], base, [("Patina water stains", layer)])  # Multiply
    assert np.allclose(out[:, :, 0], [[0.4, 0.8], [0.6, 0.4]])


def test_a_job_without_a_preview_says_so_and_a_bad_side_is_refused(tmp_path):
    wall = _wall((64, 48))
    strokes = np.zeros((48, 64, 4), np.float32)
    with pytest.raises(JobError, match="Segment by Scribbles has no preview"):
        run_job(Request("segment", {}, {"image": from_array(wall),
                                        "scribbles": from_array(strokes)}, preview=100))
    from patina.hosts.protocol import load_request, save_request

    save_request(tmp_path, Request("water_stains", {}, {"image": from_array(wall)}, SOURCE,
                                   preview=-3), patina.__version__)
    with pytest.raises(JobError, match="preview must be a side"):
        load_request(tmp_path)


def test_the_bridge_gives_the_same_preview():
    request = Request("water_stains", {}, {"image": from_array(_wall())}, SOURCE, preview=120)
    bridge = Bridge(sys.executable, patina.__version__)
    try:
        remote = bridge.run(request).layers[0][1]
    finally:
        bridge.close()
    assert remote == run_job(request).layers[0][1]
