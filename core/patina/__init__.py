"""Patina: real-world appearance for photographs.

Methods of Y. Endo's 2017 thesis as plain functions over float32 H x W x C
arrays in [0, 1]: water-flow stains (:func:`water_stains`), weathering with
geometric details (:func:`weather`, :func:`deweather`,
:func:`weathering_transfer`, :class:`WeatheringSession`), reflection
matting and compositing on water (:func:`reflection_matte`) and edit
propagation from strokes (:func:`segment`, :func:`colorize`, :func:`recolor`,
:func:`tone`). The ``patina`` command and the GIMP 3 and Krita 5 plug-ins sit on top.

Modules: the methods :mod:`.stains`, :mod:`.weathering`, :mod:`.reflection` and
:mod:`.propagation`; what they stand on, :mod:`.inputs` (the user's controls),
:mod:`.image` (files in and out), :mod:`.validate` (input checks),
:mod:`.errors`, :mod:`.progress`, :mod:`.naming` (how host items are named),
:mod:`.specs` (every method's parameters, written once) and :mod:`.samples`
(the bundled photos); above them, :mod:`.cli` with :mod:`.commands` (the
``patina`` command, also ``python -m patina``: :mod:`.__main__`), :mod:`.hosts`
(the layer the GIMP and Krita plug-ins use) and :mod:`.bridge` (the process
a plug-in runs the core in).

Only :mod:`.errors` is imported at once: everything else (numpy, OpenCV, and
the methods, which pull in torch and numba) loads on first use, so that the
``patina`` command starts without them.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import errors
from .errors import Cancelled, InputError, PatinaError

__version__ = "0.1.0"

#: The submodules imported on first attribute access (``patina.image``).
_SUBMODULES = ("image", "inputs", "progress", "validate")
# Public name -> module that defines it, imported on first attribute access.
_LAZY: dict[str, str] = {
    "Scribbles": ".inputs", "parse_polyline": ".inputs", "read_mask": ".inputs",
    "read_paths": ".inputs", "read_scribbles": ".inputs",
    "StainParameters": ".stains", "StainResult": ".stains", "water_stains": ".stains",
    "segment": ".propagation",
    "colorize": ".propagation",
    "recolor": ".propagation",
    "tone": ".propagation",
    "Propagator": ".propagation",
    "EstimationOptions": ".propagation", "SmoothingOptions": ".propagation",
    "FusionOptions": ".propagation", "LearningOptions": ".propagation",
    "Segmentation": ".propagation",
    "reflection_matte": ".reflection",
    "ReflectionMatte": ".reflection",
    "MattingParameters": ".reflection",
    "ReflectionObject": ".reflection",
    "WeatheringParameters": ".weathering", "WeatheringResult": ".weathering",
    "WeatheringSession": ".weathering",
    "weather": ".weathering", "deweather": ".weathering", "weathering_transfer": ".weathering",
}

__all__ = [
    "Cancelled",
    "InputError",
    "PatinaError",
    "__version__",
    "errors",
    *_SUBMODULES,
]
__all__ += _LAZY
__all__.sort(key=str.casefold)


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'patina' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | set(_SUBMODULES))
