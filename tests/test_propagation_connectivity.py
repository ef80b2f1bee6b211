"""Each label's regions connected to its strokes: known answers on small grids, and end to end."""

import numpy as np

import patina
from patina import Scribbles
from patina.propagation.connectivity import connect_to_strokes


def test_regions_without_their_labels_stroke_go_to_their_neighbours():
    labels = np.zeros((12, 16), np.int32)
    labels[2:8, 2:8] = 1  # stroked region of label 1 ...
    labels[4:6, 4:6] = 0  # ... with a hole of label 0 that holds no stroke
    labels[9:11, 12:15] = 1  # an island of label 1 far from its stroke
    strokes = np.full(labels.shape, -1, np.int32)
    strokes[3, 3] = 1
    strokes[0, :] = 0
    before = labels.copy()
    out = connect_to_strokes(labels, strokes, 2)
    np.testing.assert_array_equal(labels, before)  # the caller's array is not modified
    expected = np.zeros_like(labels)
    expected[2:8, 2:8] = 1  # the hole filled, the island gone
    np.testing.assert_array_equal(out, expected)
    assert out.dtype == np.int32


def test_a_seam_narrower_than_the_gap_cuts_nothing_off():
    labels = np.zeros((20, 30), np.int32)
    labels[5:15, 3:12] = 1
    labels[5:15, 14:20] = 1  # two columns of label 0 between the parts
    strokes = np.full(labels.shape, -1, np.int32)
    strokes[0, 0] = 0
    strokes[10, 5] = 1
    np.testing.assert_array_equal(connect_to_strokes(labels, strokes, 2, gap=1), labels)
    cut = connect_to_strokes(labels, strokes, 2, gap=0)
    assert cut[5:15, 14:20].sum() == 0 and cut[5:15, 3:12].all()
    np.testing.assert_array_equal(connect_to_strokes(labels, strokes, 2, gap=0),
                                  connect_to_strokes(labels, strokes, 2))


def test_nested_orphans_three_labels_and_an_unstroked_label():
    labels = np.zeros((20, 20), np.int32)
    labels[:, 10:] = 1
    labels[4:16, 2:8] = 2  # label 2 inside label 0's half, no stroke of label 2 ...
    labels[7:13, 4:6] = 1  # ... enclosing an island of label 1, cut off from label 1's half
    labels[16:19, 14:18] = 2  # label 2's stroked region, inside label 1's half
    strokes = np.full(labels.shape, -1, np.int32)
    strokes[0, 0] = 0
    strokes[0, 19] = 1
    strokes[17, 15] = 2
    out = connect_to_strokes(labels, strokes, 3)
    # Label 2's left region goes to label 0 around it; the island inside it, whose
    # neighbours are then label 0's, goes to label 0 too.
    expected = np.zeros_like(labels)
    expected[:, 10:] = 1
    expected[16:19, 14:18] = 2
    np.testing.assert_array_equal(out, expected)
    # With a stroke of label 2 inside that region, the region stays and the island goes to 2.
    strokes[5, 3] = 2
    expected[4:16, 2:8] = 2
    np.testing.assert_array_equal(connect_to_strokes(labels, strokes, 3), expected)
    # A label with no stroke pixel (one lost when strokes are scaled down) keeps its regions.
    strokes[strokes == 2] = -1
    np.testing.assert_array_equal(connect_to_strokes(labels, strokes, 3), expected)


def test_segment_selects_the_stroked_object_not_its_twin():
    rng = np.random.default_rng(0)
    image = np.full((48, 72, 3), 0.1, np.float32) + rng.normal(0, 0.02, (48, 72, 3)).astype(
        np.float32)
    image[14:34, 6:26] = (0.9, 0.8, 0.3)  # stroked object
    image[14:34, 46:66] = (0.9, 0.8, 0.3)  # its unstroked twin
    image = np.clip(image, 0, 1)
    labels = np.full((48, 72), -1, np.int32)
    labels[20:28, 12:20] = 0
    labels[3:6, 4:68] = 1
    labels[42:45, 4:68] = 1
    strokes = Scribbles.from_labels(labels)
    mine = strokes.labels[24, 16]  # the object's label, as Scribbles numbers it
    prop = patina.Propagator(image).fit(strokes)
    seg = prop.predict()
    assert np.mean(seg.labels[14:34, 6:26] == mine) >= 0.95
    assert np.mean(seg.labels[14:34, 46:66] == mine) <= 0.01
    # The cut alone (before this step) takes the twin: the colour models and the
    # network both see the same colours there.
    assert np.mean(prop._fusion.labels[14:34, 46:66] == mine) >= 0.9
