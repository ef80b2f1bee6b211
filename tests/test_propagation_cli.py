"""The segment, colorize, recolor and tone subcommands, and the demo panels."""

import numpy as np
import pytest

import patina
from patina.cli import main
from patina.image import load, save
from patina.inputs import read_scribbles
from patina.propagation import mobile_sam


@pytest.fixture()
def files(tmp_path):
    image = np.full((40, 48, 3), 0.2, np.float32)
    image[10:30, 24:] = 0.8
    strokes = np.zeros((40, 48, 4), np.float32)
    strokes[14:26, 4:8] = [1, 0, 0, 1]  # red on the dark left
    strokes[14:26, 36:40] = [0, 0, 1, 1]  # blue on the light right
    save(tmp_path / "image.png", image)
    save(tmp_path / "strokes.png", strokes)
    marked = image.copy()
    marked[strokes[:, :, 3] > 0] = strokes[strokes[:, :, 3] > 0, :3]
    save(tmp_path / "marked.png", marked)
    return tmp_path


def test_segment_writes_labels_and_masks(files):
    out = files / "labels.png"
    code = main(["segment", str(files / "image.png"), "--scribbles", str(files / "strokes.png"),
                 "--out", str(out), "--masks-dir", str(files / "masks"), "--quiet"])
    assert code == 0
    labels = load(out)
    np.testing.assert_allclose(labels[20, 2], [1, 0, 0], atol=1 / 255)
    np.testing.assert_allclose(labels[20, 44], [0, 0, 1], atol=1 / 255)
    masks = [load(files / "masks" / f"mask_{k}.png")[:, :, 0] for k in range(2)]
    np.testing.assert_allclose(masks[0] + masks[1], 1.0, atol=2 / 255)
    assert masks[0][20, 2] > 0.9 and masks[1][20, 44] > 0.9
    marked_out = files / "labels_marked.png"
    assert main(["segment", str(files / "image.png"), "--marked", str(files / "marked.png"),
                 "--out", str(marked_out), "--no-refine", "--quiet"]) == 0
    np.testing.assert_allclose(load(marked_out)[20, 44], [0, 0, 1], atol=1 / 255)


def test_segment_with_the_sparse_control_model_matches_the_api(files):
    out = files / "scm.png"
    assert main(["segment", str(files / "image.png"), "--scribbles", str(files / "strokes.png"),
                 "--method", "scm", "--out", str(out), "--quiet"]) == 0
    image = load(files / "image.png")
    seg = patina.segment(image, read_scribbles(files / "strokes.png", like=image), method="scm")
    np.testing.assert_allclose(load(out), seg.label_image(), atol=1 / 255)
    np.testing.assert_allclose(load(out)[20, 44], [0, 0, 1], atol=1 / 255)


def test_colorize_recolor_and_tone_from_the_command_line(files, capsys):
    image, strokes = str(files / "image.png"), str(files / "strokes.png")
    photo = load(image)
    scribbles = read_scribbles(strokes=strokes, like=photo)
    runs = [
        (["colorize", image, "--marked", str(files / "marked.png")], "color.png",
         lambda: patina.colorize(photo, read_scribbles(marked=str(files / "marked.png"),
                                                       like=photo), method="levin")),
        (["recolor", image, "--scribbles", strokes, "--keep", "1"], "recolor.png",
         lambda: patina.recolor(photo, scribbles, method="levin", keep=[1])),
        (["tone", image, "--scribbles", strokes, "--exposure", "1,0"], "tone.png",
         lambda: patina.tone(photo, scribbles, [1.0, 0.0], method="levin")),
    ]
    for args, name, core in runs:
        out = files / name
        assert main([*args, "--method", "levin", "--out", str(out), "--quiet"]) == 0
        assert capsys.readouterr() == (f"wrote {out}\n", "")
        np.testing.assert_allclose(load(out), core(), atol=1 / 255)
    color, recolored, toned = (load(files / n) for _, n, _ in runs)
    assert color.shape == (40, 48, 3) and color[20, 2, 0] > color[20, 2, 2]
    # Recolor: the red-stroked dark region turns red; the kept (blue-stroked) one keeps grey.
    assert recolored[20, 2, 0] > recolored[20, 2, 2] + 0.05
    np.testing.assert_allclose(recolored[20, 44], [0.8, 0.8, 0.8], atol=0.02)
    assert toned[20, 2, 0] > 0.25 and abs(toned[20, 44, 0] - 0.8) < 0.02


def test_bad_command_line_input_exits_2(files, capsys):
    image, strokes = str(files / "image.png"), str(files / "strokes.png")
    before = sorted(p.name for p in files.iterdir())
    code = main(["tone", image, "--scribbles", strokes, "--exposure", "1",
                 "--out", str(files / "tone.png"), "--quiet"])
    assert (code, capsys.readouterr()) == (2, ("", (
        "patina tone: error: --exposure: expected 2 EV values (one per stroke colour, in order "
        "of first appearance), got '1.0'\n")))
    code = main(["segment", image, "--scribbles", image, "--out", str(files / "x.png")])
    assert (code, capsys.readouterr()) == (2, ("", (
        "patina segment: error: --scribbles: expected an RGBA layer (strokes on transparency), "
        "got an array of shape (40, 48, 3) and dtype float32 (use --marked for strokes painted "
        "over the image)\n")))
    code = main(["segment", image, "--scribbles", strokes, "--out", image])
    assert (code, capsys.readouterr()) == (2, ("", (
        f"patina segment: error: --out: expected an output file that is not one of the inputs, "
        f"got {image!r} (refusing to overwrite an input)\n")))
    assert sorted(p.name for p in files.iterdir()) == before
    np.testing.assert_allclose(load(image)[20, 44], [0.8, 0.8, 0.8], atol=1 / 255)


def test_demo_panels(demo_panels):
    panels = [p for p in demo_panels if p.command in ("segment", "colorize", "recolor", "tone")]
    # DeepProp's segmentation, then its peers on the same strokes: cv2.grabCut, and
    # MobileSAM where its weights are installed.
    peers = 2 if mobile_sam.available() else 1
    assert [p.command for p in panels] == ["segment"] * (1 + peers) + ["colorize", "recolor",
                                                                       "tone"]
    for panel in panels:
        assert panel.result.ndim == 3 and panel.result.shape[2] == 3
        assert panel.result.dtype == np.float32
        assert 0 <= panel.result.min() and panel.result.max() <= 1
        # The strokes are drawn opaque, each in its label's one colour.
        on = panel.controls[:, :, 3] == 1
        assert 0.005 < on.mean() < 0.3
        assert len(np.unique(panel.controls[on, :3], axis=0)) <= 16
    *_, colorize, recolor, tone = panels
    # A grey rose in, a coloured one out.
    assert np.ptp(colorize.image, axis=2).max() <= 3 / 255
    assert np.ptp(colorize.result, axis=2).mean() > 0.05
    # Recolor keeps the background (nearly) and turns the fur red; tone darkens the
    # background by 1.5 EV.
    background, fur = (slice(40, 260), slice(400, 450)), (slice(120, 200), slice(200, 280))
    change = np.abs(recolor.result - recolor.image).mean(axis=2)
    assert change[background].mean() < 0.05 < 0.15 < change[fur].mean()
    red = recolor.result[fur].mean(axis=(0, 1))
    assert red[0] > 0.75 and red[1] < 0.3 and red[2] < 0.3
    assert tone.result[background].mean() < 0.75 * tone.image[background].mean()


def test_segment_encoder_option_reaches_the_fusion_options():
    from patina.cli import build_parser
    from patina.commands.propagate import _options
    from patina.propagation import FusionOptions

    base = ["segment", "image.png", "--scribbles", "strokes.png", "--out", "out.png"]
    args = build_parser().parse_args([*base, "--encoder", "none", "--no-refine"])
    assert _options(args)["fusion"] == FusionOptions(refine=False, encoder="none")
    assert "fusion" not in _options(build_parser().parse_args(base))  # the spec's defaults
    with pytest.raises(SystemExit):
        build_parser().parse_args([*base, "--encoder", "sam2"])
