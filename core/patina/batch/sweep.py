"""Sweeps: reproducible job files varying seeds and parameters over a folder of images."""

from __future__ import annotations

import glob
import itertools
import math
import os
import shlex
from pathlib import Path

from ..errors import InputError
from .jobs import batch_commands

__all__ = ["sweep"]


def _format_value(value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    return str(value) if isinstance(value, int) else format(value, "g")


def _field(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def sweep(spec: dict, cwd: str | os.PathLike | None = None) -> list[str]:
    """Job-file lines varying seeds and parameters over a folder of images, reproducibly.

    Parameters
    ----------
    spec : dict
        ``command`` (a subcommand that writes files); ``images`` (a glob such as
        ``"photos/*.jpg"``, relative to ``cwd``, or a list of paths; taken in sorted
        order); ``args`` (fixed arguments, list of str); ``grid`` (option -> list of
        values: every combination is a job); ``random`` (``{"count": K, "seed": S,
        "ranges": {option: [low, high]}}``: K draws per grid point, uniform in each
        range, from a generator seeded with S, rounded to 4 significant digits);
        ``outputs`` (option -> path template, e.g. ``{"--out":
        "out/{stem}_{index:03d}.png"}``). Templates (in ``args`` and ``outputs``) may
        use ``{stem}``, ``{name}``, ``{dir}`` and ``{image}`` of the image, ``{index}``
        (the job's number for that image, from 0), ``{job}`` (its number in the file)
        and every varied option by name (``{seed}``, ``{water_amount}``).
    cwd : path-like, optional
        The folder the glob is relative to (default: the current one).

    Returns
    -------
    list of str
        The job file's lines: the same spec over the same images gives the same lines.
    """
    import numpy as np

    if not isinstance(spec, dict):
        raise InputError("spec", "a dict (the sweep's JSON object)", spec)
    known = {"command", "images", "args", "grid", "random", "outputs"}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise InputError("spec", f"only the keys {', '.join(sorted(known))}", unknown)
    command = spec.get("command")
    commands = batch_commands()
    if not isinstance(command, str) or command not in commands:
        raise InputError("spec.command", f"a subcommand that writes files ({', '.join(commands)})",
                         command)
    base = os.fspath(cwd) if cwd is not None else os.getcwd()
    images = spec.get("images")
    if isinstance(images, str):
        paths = sorted(p for p in glob.glob(images, root_dir=base, recursive=True)
                       if os.path.isfile(os.path.join(base, p)))
    elif isinstance(images, list) and all(isinstance(p, str) for p in images):
        paths = sorted(images)
    else:
        raise InputError("spec.images", "a glob (str) or a list of image paths", images)
    if not paths:
        raise InputError("spec.images", "a glob matching at least one file", images)
    fixed = spec.get("args", [])
    if not isinstance(fixed, list) or not all(isinstance(a, str) for a in fixed):
        raise InputError("spec.args", "a list of str", fixed)
    grid = spec.get("grid", {})
    if not isinstance(grid, dict) or not all(
            isinstance(k, str) and k.startswith("--") and isinstance(v, list) and v
            for k, v in grid.items()):
        raise InputError("spec.grid", "an object of --option: [values, ...] (non-empty)", grid)
    rand = spec.get("random", {"count": 1, "ranges": {}})
    count, seed, ranges = _random_spec(rand)
    outputs = spec.get("outputs")
    if not isinstance(outputs, dict) or not outputs or not all(
            isinstance(k, str) and k.startswith("--") and isinstance(v, str)
            for k, v in outputs.items()):
        raise InputError("spec.outputs", "an object of --option: path template", outputs)
    rng = np.random.default_rng(seed)
    options = sorted(grid)
    lines: list[str] = []
    for image in paths:
        p = Path(image)
        index = 0
        for values in itertools.product(*(grid[o] for o in options)):
            for _ in range(count):
                chosen = dict(zip(options, values, strict=True))
                for option in sorted(ranges):
                    low, high = ranges[option]
                    chosen[option] = float(f"{rng.uniform(low, high):.4g}")
                fields = {"stem": p.stem, "name": p.name, "dir": str(p.parent), "image": image,
                          "index": index, "job": len(lines),
                          **{_field(o): v for o, v in chosen.items()}}
                try:
                    argv = [command, image, *(a.format(**fields) for a in fixed)]
                    for option, value in chosen.items():
                        argv += [option, _format_value(value)]
                    for option, template in outputs.items():
                        argv += [option, template.format(**fields)]
                except (KeyError, IndexError, ValueError) as err:
                    raise InputError("spec", "templates using only {stem}, {name}, {dir}, "
                                     "{image}, {index}, {job} and the varied options",
                                     str(err)) from None
                lines.append(shlex.join(argv))
                index += 1
    return lines


def _random_spec(rand) -> tuple[int, int, dict[str, tuple[float, float]]]:
    if not isinstance(rand, dict) or set(rand) - {"count", "seed", "ranges"}:
        raise InputError("spec.random", "an object with count, seed and ranges", rand)
    count, seed, ranges = rand.get("count", 1), rand.get("seed", 0), rand.get("ranges", {})
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError("spec.random.count", "a whole number >= 1", count)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("spec.random.seed", "a whole number >= 0", seed)
    checked = {}
    for option, bounds in (ranges.items() if isinstance(ranges, dict) else [(None, None)]):
        ok = (isinstance(option, str) and option.startswith("--") and isinstance(bounds, list)
              and len(bounds) == 2 and all(isinstance(b, (int, float)) for b in bounds)
              and all(math.isfinite(b) for b in bounds) and bounds[0] <= bounds[1])
        if not ok:
            raise InputError("spec.random.ranges", "an object of --option: [low, high]", ranges)
        checked[option] = (float(bounds[0]), float(bounds[1]))
    return count, seed, checked
