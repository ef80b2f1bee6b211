"""How host items are named: the one rule the SVG reader and the host layer share.

A path (or layer) belongs to a role when its name starts with the role's word,
case and surrounding spaces ignored (``Source 2`` is a ``source`` path). Standard
library only: :mod:`patina.inputs.svg` (the core) and :mod:`patina.hosts.roles`
(above it) both import it, and ``patina install-plugin`` copies it next to a
plug-in with the host layer.
"""

from __future__ import annotations

__all__ = ["PATH_ROLES", "POINT_ROLES", "SCRIBBLES_LAYER", "is_named", "path_role"]

#: The layer whose strokes the propagation and reflection jobs read.
SCRIBBLES_LAYER = "scribbles"
#: The roles of named paths, in the order a name is matched against them.
PATH_ROLES = ("source", "terminal", "mesh", "contact")
#: Roles whose path gives its anchor points (all strokes joined), not polylines.
POINT_ROLES = ("mesh",)


def is_named(name: str, prefix: str) -> bool:
    """Whether a host item called ``name`` belongs to ``prefix`` (case and spaces ignored)."""
    return name.strip().lower().startswith(prefix.lower())


def path_role(name: str) -> str | None:
    """The role of a path from its name: ``Source 2`` -> ``source``; None if it has none."""
    return next((role for role in PATH_ROLES if is_named(name, role)), None)
