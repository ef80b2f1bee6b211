"""Sample images bundled with Patina (see ``samples/ATTRIBUTION.md``) and scikit-image's."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from .errors import InputError
from .image import load

__all__ = ["SAMPLES", "load_sample", "sample_path"]

# name -> (file in patina/samples, or "skimage:<name>"), description
SAMPLES: dict[str, tuple[str, str]] = {
    "cement_blocks": ("cement_blocks.jpg", "a cement-block wall (Achim Hering, CC BY-SA 3.0)"),
    "lighthouse": ("lighthouse.jpg", "a brick lighthouse (Tux Paint, GPL-2+)"),
    "wool_mill_machine": ("wool_mill_machine.jpg",
                          "rusty wool-mill gears with green paint (Tux Paint, GPL-2+)"),
    "mossy_bark": ("mossy_bark.jpg", "grey bark with yellow-green lichen (Tux Paint, GPL-2+)"),
    "fig_bowl": ("fig_bowl.jpg", "an orange bowl on stained concrete (Trevor \"Freespace\", "
                 "CC BY 4.0, downscaled)"),
    "white_siding": ("white_siding.jpg",
                     "white wooden siding (Aitzol Berasategi, CC BY 4.0, cropped)"),
    "rust_texture": ("rust_texture.png",
                     "a tileable rust pattern (gimp-data-extras, GPL-2+)"),
    "rose_gray": ("rose_gray.png", "a grey rose photograph (Pexels)"),
    "rose_marked": ("rose_marked.png", "the grey rose with colour strokes (Levin style)"),
    "lake_darkest_hour": ("lake_darkest_hour.jpg", "a misty lake at dusk (Risto Saukonpää, "
                          "LGPL-3)"),
    "lake_summer_1am": ("lake_summer_1am.jpg", "a calm lake under a pink sky (Risto Saukonpää, "
                        "LGPL-3)"),
    "lake_evening_glow": ("lake_evening_glow.jpg", "rowing boats on a lake shore at sunset "
                          "(Ian Hex, LGPL-3)"),
    "lake_cold_ripple": ("lake_cold_ripple.jpg", "a pier over still water in fog (Risto "
                         "Saukonpää, LGPL-3)"),
    "brick": ("skimage:brick", "scikit-image's brick wall texture"),
    "chelsea": ("skimage:chelsea", "scikit-image's cat photograph"),
}


def sample_path(name: str) -> Path:
    """Path of a bundled sample file (not for scikit-image's samples)."""
    if name not in SAMPLES or SAMPLES[name][0].startswith("skimage:"):
        files = [k for k, v in SAMPLES.items() if not v[0].startswith("skimage:")]
        raise InputError("name", "one of " + ", ".join(files), name)
    return Path(str(resources.files("patina") / "samples" / SAMPLES[name][0]))


def load_sample(name: str) -> np.ndarray:
    """A sample image as float32 H x W x C in [0, 1]."""
    if name not in SAMPLES:
        raise InputError("name", "one of " + ", ".join(SAMPLES), name)
    source = SAMPLES[name][0]
    if source.startswith("skimage:"):
        from skimage import data
        from skimage.util import img_as_float32

        array = img_as_float32(getattr(data, source.split(":", 1)[1])())
        return array[:, :, None] if array.ndim == 2 else array
    return load(sample_path(name))
