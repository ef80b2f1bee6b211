"""Honest words: the README, the package description and ``patina --help`` name exactly the
methods and hosts that exist."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import patina
from patina.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
_TOOLS = {"demo", "doctor", "install-plugin"}


def _commands() -> set[str]:
    parser = build_parser()
    return set(next(a for a in parser._actions if a.dest == "command").choices)


def _texts() -> dict[str, str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    return {"README.md": (ROOT / "README.md").read_text(encoding="utf-8"),
            "pyproject description": project["description"],
            "patina --help": build_parser().description,
            "patina docstring": patina.__doc__}


def _exists() -> dict[str, bool]:
    """What a text may (and must) mention: a word -> whether the thing exists."""
    commands = _commands()
    return {
        "stains": "stains" in commands,
        "weathering": any(c.startswith("weather") for c in commands),
        "reflection": any(c.startswith("reflection") for c in commands),
        "gimp": (ROOT / "plugins" / "gimp").is_dir(),
        "krita": (ROOT / "plugins" / "krita").is_dir(),
    }


@pytest.mark.parametrize("name", list(_texts()))
def test_texts_name_what_exists_and_nothing_else(name):
    text = _texts()[name].lower()
    for word, exists in _exists().items():
        assert (word in text) == exists, f"{name}: {word!r} {'missing' if exists else 'named'}"
    assert "propagation" in text


def test_readme_shows_every_method_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for command in sorted(_commands() - _TOOLS):
        assert f"patina {command} " in readme, command


def test_each_package_docstring_lists_its_modules():
    import importlib
    import pkgutil
    import re

    root = Path(patina.__file__).parent
    missing = {}
    for init in sorted(root.rglob("__init__.py")):
        if {"samples", "plugins"} & set(init.relative_to(root).parts):
            continue
        package = ".".join(init.parent.relative_to(root.parent).parts)
        doc = importlib.import_module(package).__doc__ or ""
        absent = [m.name for m in pkgutil.iter_modules([str(init.parent)])
                  if not re.search(rf":mod:`[\w.]*\.{re.escape(m.name)}`", doc)]
        if absent:
            missing[package] = absent
    assert missing == {}


def _section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end]


def _input_words(item) -> list[str]:
    """How a README host section must name a job's input (its host-side name)."""
    if item.role == "scribbles":
        return ["`scribbles`"]
    if item.role == "region":
        return ["selection"]
    if item.role == "paths":
        return [f"`{role}" for role in item.path_roles]
    if item.role == "layers_by_prefix":
        return [f"`{item.name}...`"]
    if item.role in ("point_pair", "mask_layer"):
        return [f"`{item.name}`"]
    return []  # the image (the layer it runs on), a file an earlier job kept


@pytest.mark.parametrize("title", ["GIMP 3", "Krita 5"])
def test_readme_host_sections_name_every_job_with_its_inputs(title):
    from patina import hosts

    section = _section((ROOT / "README.md").read_text(encoding="utf-8"), title)
    bullets = section.split("\n- ")
    missing = {}
    for job in hosts.JOBS.values():
        name = f"**{job.label}...**"
        mine = [b for b in bullets if name in b]
        words = [w for item in job.inputs for w in _input_words(item)]
        absent = [w for w in words if not any(w in b for b in mine)]
        if not mine or absent:
            missing[job.label] = absent or "no bullet"
    assert missing == {}
