"""Running jobs in-process and through `python -m patina.bridge`: same result, errors, cancel."""

import subprocess
import sys

import numpy as np
import pytest

import patina
from patina.hosts import (
    JOBS,
    JobCancelled,
    JobError,
    Request,
    read_config,
    run_remote,
    write_config,
)
from patina.hosts.run import from_array, run_job, to_array
from patina.samples import load_sample

VERSION = patina.__version__


@pytest.fixture(scope="module")
def wall():
    return load_sample("cement_blocks")[100:164:2, 200:296:2].copy()  # 32 x 48


def stains_request(wall, **params):
    return Request("water_stains", {"water_amount": 60.0, "seed": 2, **params},
                   {"image": from_array(wall)},
                   {"source": [[[4.0, 3.0], [40.0, 3.0]]], "terminal": [[[0.0, 28.0],
                                                                         [47.0, 28.0]]]})


def test_stains_job_defaults_are_the_core_defaults():
    from patina.stains import StainParameters
    from patina.stains.render import DEFAULT_COLOR, parse_color

    job = JOBS["water_stains"]
    for name, (low, high) in patina.stains.params.RANGES.items():
        param = job.param(name)
        assert (param.low, param.high, param.default) == \
            (low, high, getattr(StainParameters(), name))
    np.testing.assert_allclose(job.param("color").default, parse_color(DEFAULT_COLOR), atol=1e-6)


def test_in_process_equals_core_and_bridge(wall):
    request = stains_request(wall)
    calls = []
    result = run_job(request, lambda f, m: calls.append(f))
    assert [name for name, _ in result.layers] == ["Patina water stains"]
    layer = to_array(result.layers[0][1])
    core = patina.water_stains(wall, [np.array([[4.0, 3.0], [40.0, 3.0]])],
                               [np.array([[0.0, 28.0], [47.0, 28.0]])], water_amount=60.0,
                               seed=2, color=JOBS["water_stains"].param("color").default)
    np.testing.assert_array_equal(layer, core.layer)
    assert layer[..., 3].max() > 0.05 and calls and calls == sorted(calls)
    seen = []
    remote = run_remote(request, sys.executable, VERSION, lambda f, m: seen.append((f, m)))
    assert remote.layers[0][0] == "Patina water stains"
    assert remote.layers[0][1].data == result.layers[0][1].data  # bit for bit
    assert len(seen) == len(calls) and [f for f, _ in seen] == pytest.approx(calls, abs=1e-4)


def test_region_blends_result_with_source(wall):
    # colorize, recolor and tone results are blended by the selection: exact inside and
    # outside it, alpha from the result.
    from patina.hosts.run import within_region

    image = np.random.default_rng(0).random((5, 6, 4)).astype(np.float32)
    result = np.random.default_rng(1).random((5, 6, 4)).astype(np.float32)
    region = np.zeros((5, 6), np.float32)
    region[:, 3:] = 1.0
    region[0, 0] = 0.25
    out = within_region(result, image, region)
    assert within_region(result, image, None) is result
    np.testing.assert_array_equal(out[:, 3:], result[:, 3:])
    np.testing.assert_array_equal(out[1:, :3, :3], image[1:, :3, :3])
    np.testing.assert_array_equal(out[..., 3], result[..., 3])
    np.testing.assert_allclose(out[0, 0, :3], 0.75 * image[0, 0, :3] + 0.25 * result[0, 0, :3],
                               rtol=1e-6)


def test_core_errors_become_job_errors(wall):
    outside = stains_request(wall)
    outside.paths["source"] = [[[4.0, 300.0], [40.0, 300.0]]]
    with pytest.raises(JobError, match=r"^Water Stains: sources\[0\]: expected a line crossing"):
        run_job(outside)
    with pytest.raises(JobError, match=r"^Water Stains: sources\[0\]: expected a line crossing"):
        run_remote(outside, sys.executable, VERSION)
    with pytest.raises(JobError, match=r"installed from Patina 0\.0\.1"):
        run_remote(stains_request(wall), sys.executable, "0.0.1")
    with pytest.raises(JobError, match="no Patina job 'blur'"):
        run_remote(Request("blur", {}, {"image": from_array(wall)}), sys.executable, VERSION)
    with pytest.raises(JobError, match="cannot start the Patina bridge"):
        run_remote(stains_request(wall), "/nonexistent/python", VERSION)


def test_cancel_stops_in_process_and_bridge(wall):
    def cancel(fraction, message):
        raise patina.Cancelled("stop")

    with pytest.raises(JobCancelled, match=r"^Water Stains was cancelled$"):
        run_job(stains_request(wall), cancel)

    def cancel_remote(fraction, message):
        raise JobCancelled("stop")

    with pytest.raises(JobCancelled, match=r"^stop$"):
        run_remote(stains_request(wall), sys.executable, VERSION, cancel_remote)


def test_bridge_stops_when_stdin_closes(tmp_path, wall):
    from patina.hosts import save_request

    save_request(tmp_path, stains_request(wall, water_amount=3000.0), VERSION)
    out = subprocess.run([sys.executable, "-m", "patina.bridge", "run", "--watch-stdin",
                          str(tmp_path)], stdin=subprocess.DEVNULL, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 3 and out.stdout.splitlines()[-1] == "cancelled"
    assert not (tmp_path / "result.json").exists()


def test_config_round_trip_and_missing(tmp_path):
    write_config(tmp_path, "/usr/bin/python3", "1.2")
    assert read_config(tmp_path) == {"python": "/usr/bin/python3", "version": "1.2"}
    with pytest.raises(JobError, match="install-plugin"):
        read_config(tmp_path / "none")


@pytest.fixture(scope="module")
def scribbled():
    image = load_sample("lighthouse")[::12, ::12][:24, :32].astype(np.float32)
    strokes = np.zeros((24, 32, 4), np.float32)
    strokes[2:5, 2:12] = (0.9, 0.1, 0.1, 1)
    strokes[16:20, 20:30] = (0.1, 0.2, 0.9, 1)
    return image, strokes


@pytest.mark.parametrize(("job", "params", "core"), [
    ("segment", {"method": "ip", "select_label": 1},
     lambda i, s: patina.segment(i, s, method="ip", seed=0)),
    ("colorize", {"method": "levin"}, lambda i, s: patina.colorize(i, s, method="levin", seed=0)),
    ("recolor", {"method": "ip"}, lambda i, s: patina.recolor(i, s, method="ip", seed=0)),
    ("tone", {"method": "ip", "exposure": "1.5, -2"},
     lambda i, s: patina.tone(i, s, [1.5, -2.0], method="ip", seed=0)),
])
def test_propagation_jobs_give_the_core_result(scribbled, job, params, core):
    image, strokes = scribbled
    alpha = np.linspace(0.2, 1, 32, dtype=np.float32)[None, :, None] * np.ones((24, 1, 1))
    rgba = np.concatenate([image, alpha.astype(np.float32)], axis=2)
    request = Request(job, params, {"image": from_array(rgba), "scribbles": from_array(strokes)})
    result = run_job(request)
    (name, layer), = result.layers
    assert name == JOBS[job].outputs[0].name
    got = to_array(layer)
    want = core(image, strokes)
    if job == "segment":
        np.testing.assert_array_equal(to_array(result.selection)[:, :, 0], want.mask(1))
        want = want.label_image()
    else:
        assert result.selection is None
    np.testing.assert_allclose(got[:, :, :3], want[:, :, :3], atol=1e-6)
    np.testing.assert_array_equal(got[:, :, 3], rgba[:, :, 3])  # alpha passes through
    with pytest.raises(JobError, match=f"^{JOBS[job].label}: "):
        run_job(Request(job, params, {"image": from_array(rgba),
                                      "scribbles": from_array(np.zeros((24, 32, 4), np.float32))}))
