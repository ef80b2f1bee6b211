"""``patina reflection-matte`` and ``reflection-composite`` on files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from reflection_scenes import make_scene

import patina
from patina.cli import main
from patina.image import load, save


@pytest.fixture
def files(tmp_path):
    scene = make_scene(seed=21)
    save(tmp_path / "lake.png", scene.image, bits=16)
    save(tmp_path / "region.png", scene.region.astype(np.float32))
    save(tmp_path / "strokes.png", scene.strokes)
    obj = np.zeros((*scene.region.shape, 4), np.float32)
    obj[40:120, 140:150] = (0.9, 0.1, 0.1, 1)
    save(tmp_path / "pole.png", obj)
    return scene, tmp_path


def test_matte_then_composite(files):
    scene, d = files
    assert main(["reflection-matte", str(d / "lake.png"), "--region", str(d / "region.png"),
                 "--scribbles", str(d / "strokes.png"), "--out-dir", str(d / "m"), "--flat",
                 "--quiet"]) == 0
    meta = json.loads((d / "m" / "matte.json").read_text())
    assert set(meta) >= {"transmission", "theta_o_deg", "phi_deg", "ior", "alpha0", "kernel"}
    assert meta["kernel"] is None and meta["ior"] == 1.33
    assert abs(meta["theta_o_deg"] - scene.theta_o_deg) <= 2
    assert np.abs(np.array(meta["transmission"]) - scene.transmission).max() <= 0.02
    import cv2

    for name in ("alpha.png", "reflection.png"):
        raw = cv2.imread(str(d / "m" / name), cv2.IMREAD_UNCHANGED)
        assert raw.dtype == np.uint16
    alpha = load(d / "m" / "alpha.png")[:, :, 0]
    assert np.sqrt(np.mean((alpha[scene.region] - scene.alpha[scene.region]) ** 2)) <= 0.03
    assert main(["reflection-composite", str(d / "lake.png"), "--matte", str(d / "m"),
                 "--object", str(d / "pole.png"), "--out", str(d / "out.png"), "--quiet"]) == 0
    out = load(d / "out.png")
    matte = patina.ReflectionMatte.load(d / "m")
    expected = matte.composite(load(d / "lake.png"), load(d / "pole.png"))
    assert np.abs(out - expected).max() <= 1 / 255 + 1e-6
    assert np.abs(out - scene.image).max() > 0.1


def test_composite_options_and_bad_input(files, capsys):
    scene, d = files
    main(["reflection-matte", str(d / "lake.png"), "--region", str(d / "region.png"),
          "--scribbles", str(d / "strokes.png"), "--out-dir", str(d / "m"), "--kernel", "9",
          "--quiet"])
    assert json.loads((d / "m" / "matte.json").read_text())["kernel"] == 9
    contact = np.zeros(scene.region.shape, np.float32)
    contact[110:121, 130:160] = 1
    save(d / "contact.png", contact)
    assert main(["reflection-composite", str(d / "lake.png"), "--matte", str(d / "m"),
                 "--object", str(d / "pole.png"), "--at", "200,130", "--height", "5",
                 "--contact", str(d / "contact.png"), "--out", str(d / "o2.png"),
                 "--quiet"]) == 0
    top = scene.region.copy()
    top[0] = True
    save(d / "top.png", top.astype(np.float32))
    assert main(["reflection-matte", str(d / "lake.png"), "--region", str(d / "top.png"),
                 "--scribbles", str(d / "strokes.png"), "--out-dir", str(d / "bad")]) == 2
    assert "not touching the image's top edge" in capsys.readouterr().err
    assert not (d / "bad").exists()
    assert main(["reflection-composite", str(d / "lake.png"), "--matte", str(d),
                 "--object", str(d / "pole.png"), "--out", str(d / "o3.png")]) == 2
    assert "missing matte.json" in capsys.readouterr().err
    assert main(["reflection-composite", str(d / "lake.png"), "--matte", str(d / "m"),
                 "--object", str(d / "pole.png"), "--out", str(d / "lake.png")]) == 2
    assert main(["reflection-matte", str(d / "lake.png"), "--region", str(d / "region.png"),
                 "--scribbles", str(d / "strokes.png"), "--out-dir", str(d / "m4"),
                 "--kernel", "4"]) == 2
    assert "--kernel: expected an odd integer in [3, 99], got 4" in capsys.readouterr().err
    assert not (d / "m4").exists()


def test_matte_files_are_written_all_or_none(files, capsys):
    _, d = files
    (d / "m" / "reflection.png").mkdir(parents=True)  # one of the three cannot be written
    argv = ["reflection-matte", str(d / "lake.png"), "--region", str(d / "region.png"),
            "--scribbles", str(d / "strokes.png"), "--out-dir", str(d / "m"), "--flat",
            "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("patina reflection-matte: error: --out-dir")
    assert sorted(p.name for p in (d / "m").iterdir()) == ["reflection.png"]
    (d / "m" / "reflection.png").rmdir()
    assert main([*argv[:-3], str(d / "new" / "m"), "--flat", "--quiet"]) == 0
    assert sorted(p.name for p in (d / "new" / "m").iterdir()) == [
        "alpha.png", "matte.json", "reflection.png"]
    # an input inside the folder is never written over
    (d / "m" / "alpha.png").write_bytes((d / "lake.png").read_bytes())
    before = (d / "m" / "alpha.png").read_bytes()
    assert main([*argv[:1], str(d / "m" / "alpha.png"), *argv[2:]]) == 2
    assert "input" in capsys.readouterr().err
    assert (d / "m" / "alpha.png").read_bytes() == before


def test_demo_lakes_are_matted_from_their_strokes_alone():
    """No picked T or phi; the matte leaves R a colour (Eq. 5.2) over nearly all the water.

    With the transmission colours the previous demo picked by hand, R left [0, 1] on half
    of Summer 1am's water (T brighter than the near water) and on 65 % of Evening Glow's.
    """
    from patina.commands.reflection import demo_scenes, scene_inputs

    valid = {}
    for scene in demo_scenes():
        assert not {"transmission", "phi_deg"} & set(scene["options"])
        image, region, strokes = scene_inputs(scene)
        matte = patina.reflection_matte(image, region, strokes, **scene["options"])
        water = region > 0.5
        a = matte.alpha[water][:, None]
        assert np.all(matte.transmission >= 0) and np.all(matte.transmission <= 1)
        assert a.min() >= matte.alpha0 - 1e-6 and a.max() <= 1
        r = (image[water] - (1 - a) * matte.transmission) / a  # Eq. 5.2, before clipping
        valid[scene["sample"]] = np.all((r >= -0.02) & (r <= 1.02), axis=1).mean()
    print(valid)
    assert valid["lake_darkest_hour"] > 0.95 and valid["lake_cold_ripple"] > 0.95
    assert valid["lake_summer_1am"] > 0.85 and valid["lake_evening_glow"] > 0.5
