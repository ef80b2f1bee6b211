"""DeepProp on real strokes: the GrabCut benchmark's images, when the data folder is given.

Set ``PATINA_DATA`` to the shared data folder (with ``grabcut/``); without it
these tests are skipped (the data are benchmark-only and never bundled). The
benchmark (``benchmarks/bench_propagation.py``) covers all 50 images.
"""

import os
from pathlib import Path

import numpy as np
import pytest

import patina
from patina import Scribbles
from patina.image import load

ROOT = Path(os.environ.get("PATINA_DATA", "")) / "grabcut"
NAMES = ["106024", "153077", "banana1"]
_COLORS = np.array([[1, 0, 0], [0, 0, 1]], np.float32)

pytestmark = pytest.mark.skipif(not os.environ.get("PATINA_DATA") or not ROOT.is_dir(),
                                reason="PATINA_DATA (the folder with grabcut/) not set")


def _case(name):
    """The image, set 1's stroke labels (0 object, 1 background) and the trimap."""
    from PIL import Image

    image = load(next((ROOT / "images").glob(f"{name}.*")))[:, :, :3]
    anno = np.asarray(Image.open(ROOT / "scribbles_set1" / f"{name}-anno.png"))
    labels = np.full(anno.shape, -1, np.int32)
    labels[anno == 1], labels[anno == 2] = 0, 1
    trimap = np.asarray(Image.open(ROOT / "gt_trimap" / f"{name}.png"))
    return image, labels, trimap[:, :, 0] if trimap.ndim == 3 else trimap


def _f1(found, trimap):
    valid, truth = trimap != 128, trimap == 255
    tp = np.sum(found & truth & valid)
    return 2 * tp / max(np.sum(found & valid) + np.sum(truth & valid), 1)


@pytest.mark.parametrize("name", NAMES)
def test_deepprop_alone_fits_its_strokes_and_fusion_keeps_them(name):
    image, labels, trimap = _case(name)
    strokes = Scribbles(labels, _COLORS)
    prop = patina.Propagator(image, fusion=patina.FusionOptions(refine=False)).fit(strokes)
    on = labels >= 0
    alone = prop.predict()
    assert np.mean(alone.labels[on] == labels[on]) >= 0.95
    prop.fusion = patina.FusionOptions()
    fused = prop.predict()
    assert np.mean(fused.labels[on] == labels[on]) >= 0.99
    valid = trimap != 128
    accuracy = np.mean((fused.labels == 0)[valid] == (trimap == 255)[valid])
    assert accuracy >= 0.9


# Where the default was more than 0.10 F1 below cv2.grabCut before the colour models
# started as GrabCut's do (an unstroked part of ambiguous colours: a statue's white, a
# jacket below a stroked face, an ocelot's head in the rock's colours).
@pytest.mark.parametrize("name", ["24077", "person2", "326038"])
def test_default_is_within_a_tenth_of_grabcut_on_an_ambiguous_unstroked_part(name):
    from patina.commands.propagate import _grabcut  # the demo's peer: labels > 0 against 0

    image, labels, trimap = _case(name)
    fused = patina.segment(image, Scribbles(labels, _COLORS))
    swapped = np.where(labels >= 0, 1 - labels, -1)  # the object label 1, the background 0
    grabcut = _grabcut(image, Scribbles(swapped, _COLORS[::-1])) == 1
    assert _f1(fused.labels == 0, trimap) >= _f1(grabcut, trimap) - 0.10
