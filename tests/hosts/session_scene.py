"""The hosts benchmark's Segment session scene, in one place for both of its sides: GIMP's
(``gimp_cases.bench_session``) and the run without GIMP (``benchmarks/bench_hosts.py``).
No gi here, so that the benchmark's own Python can import it.
"""

import numpy as np

from patina.samples import load_sample

# Stroke colours of the scribbles layer, in order of first appearance.
RED, BLUE, GREEN = (0.9, 0.1, 0.1), (0.1, 0.2, 0.9), (0.1, 0.8, 0.2)


def sample_pixels(sample, size):
    """RGB pixels of ``size`` (w, h) from a sample (a name or an array): subsampled by the
    largest whole step that still covers ``size``, then cropped."""
    w, h = size
    pixels = load_sample(sample) if isinstance(sample, str) else sample
    step = max(1, min(pixels.shape[0] // h, pixels.shape[1] // w))
    return pixels[::step, ::step][:h, :w, :3].astype(np.float32)


def session_strokes(size):
    """The scene's strokes and edits on the lighthouse, as ``(x, y, w, h, colour)`` rectangles.

    Twenty strokes in two colours, ten over the sky and ten over the lighthouse's roof
    and dome; then the edits, one at a time: one more stroke over the sky by the dome, as a
    user corrects a segmentation, and one of the lighthouse's strokes erased (colour None).
    """
    w, h = size

    def stroke(fx, fy, fw, colour):
        return (int(w * fx), int(h * fy), max(3, int(w * fw)), 3, colour)

    strokes = [stroke(0.05 + 0.05 * i, 0.1 + 0.035 * i, 0.05, RED) for i in range(10)]
    strokes += [stroke(fx, fy, 0.03, BLUE) for fx, fy in (
        (0.75, 0.9), (0.8, 0.85), (0.85, 0.8), (0.9, 0.75), (0.95, 0.7), (0.7, 0.95),
        (0.88, 0.92), (0.93, 0.88), (0.91, 0.45), (0.96, 0.95))]
    return strokes, [stroke(0.72, 0.2, 0.1, RED), stroke(0.91, 0.45, 0.03, None)]


def paint(pixels, rectangle):
    """Paint one ``(x, y, w, h, colour)`` rectangle into RGBA ``pixels`` in place: opaque in
    its colour, or transparent where the colour is None (an erased stroke)."""
    x, y, w, h, colour = rectangle
    pixels[y:y + h, x:x + w] = (0, 0, 0, 0) if colour is None else (*colour, 1)
