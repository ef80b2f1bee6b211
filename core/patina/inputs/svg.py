"""Control lines from SVG: paths, polylines, polygons and lines, flattened to polylines.

Transforms (nested) and the root's ``viewBox`` (with ``preserveAspectRatio``
and ``width``/``height`` in any absolute unit or percent) are applied; curves
and arcs are flattened within a tolerance (SVG 1.1, appendix F.6 for arcs).

The file is hostile until read: every number must be finite, flattening has
a cap on points per path and per file (:data:`MAX_PATH_POINTS`,
:data:`MAX_FILE_POINTS`) checked before anything is allocated, a cap on the
lines a file holds (:data:`MAX_LINES`: each one costs the methods' work), the element
tree is walked without recursion, and arithmetic is arranged so that values
up to the largest float (radii down to the smallest) neither overflow nor
divide by zero; whatever still leaves the float range is refused.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..naming import path_role
from ..validate import check_number

__all__ = ["MAX_FILE_POINTS", "MAX_LINES", "MAX_PATH_POINTS", "read_paths"]

#: Most points one path element may flatten to (a curve past it is refused, not truncated).
MAX_PATH_POINTS = 200_000
#: Most points a whole SVG file may flatten to.
MAX_FILE_POINTS = 2_000_000
#: Most polylines (paths and subpaths) a file may hold: each source line of ``patina stains``
#: emits water, and 5,000 of them ran a minute without a word; refused at once instead.
MAX_LINES = 1_000

_INKSCAPE_LABEL = "{http://www.inkscape.org/namespaces/inkscape}label"
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_COMMANDS = set("MmLlHhVvCcSsQqTtAaZz")
# CSS absolute units in pixels (CSS Values 3: 1in = 96px).
_UNITS = {"": 1.0, "px": 1.0, "in": 96.0, "cm": 96 / 2.54, "mm": 96 / 25.4, "q": 96 / 101.6,
          "pt": 96 / 72, "pc": 16.0}
_LENGTH = re.compile(r"\s*(" + _NUMBER.pattern + r")\s*(px|in|cm|mm|q|pt|pc|%)?\s*",
                     re.IGNORECASE)
_SKIPPED = ("defs", "clipPath", "mask", "symbol")


def _finite(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise InputError("svg", f"finite numbers in {what}", value,
                         "beyond the floating-point range")
    return value


def _numbers(text: str, what: str) -> list[float]:
    return [_finite(float(v), what) for v in _NUMBER.findall(text)]


class _Budget:
    """Points left for the file and for the current path element."""

    def __init__(self) -> None:
        self.file = MAX_FILE_POINTS
        self.path = MAX_PATH_POINTS

    def start_path(self) -> None:
        self.path = MAX_PATH_POINTS

    def take(self, count: float, what: str) -> int:
        """Reserve ``count`` points (a float, maybe huge or inf), before they are made."""
        if not count <= min(self.path, self.file):
            which = (f"{MAX_PATH_POINTS:,} points per path" if self.path <= self.file
                     else f"{MAX_FILE_POINTS:,} points per file")
            if count > MAX_PATH_POINTS:
                shown = f"{count:.3g}" if math.isfinite(count) else "unboundedly many"
                got, why = f"{what} needing {shown} points", "its numbers are too large for " \
                    "the tolerance; simplify it or pass a larger tolerance"
            else:
                got, why = f"{what} with more points", "simplify the drawing"
            raise InputError("svg", f"at most {which} after flattening", got, why)
        n = int(count)
        self.path -= n
        self.file -= n
        return n


def _parse_transform(text: str | None) -> np.ndarray:
    """An SVG ``transform`` attribute as a 3 x 3 matrix (the list composed left to right)."""
    matrix = np.eye(3)
    if not text:
        return matrix
    for kind, args in re.findall(r"(\w+)\s*\(([^)]*)\)", text):
        v = _numbers(args, "transforms")
        m = np.eye(3)
        try:
            if kind == "matrix" and len(v) == 6:
                m[:2] = [[v[0], v[2], v[4]], [v[1], v[3], v[5]]]
            elif kind == "translate":
                m[0, 2], m[1, 2] = v[0], (v[1] if len(v) > 1 else 0.0)
            elif kind == "scale":
                m[0, 0], m[1, 1] = v[0], (v[1] if len(v) > 1 else v[0])
            elif kind == "rotate":
                a = math.radians(math.fmod(v[0], 360.0))
                c, s = math.cos(a), math.sin(a)
                m[:2, :2] = [[c, -s], [s, c]]
                if len(v) == 3:  # about (cx, cy): translate(cx, cy) rotate(a) translate(-cx, -cy)
                    cx, cy = v[1], v[2]
                    m[0, 2] = cx - (c * cx - s * cy)
                    m[1, 2] = cy - (s * cx + c * cy)
            elif kind == "skewX":
                m[0, 1] = math.tan(math.radians(math.fmod(v[0], 180.0)))
            elif kind == "skewY":
                m[1, 0] = math.tan(math.radians(math.fmod(v[0], 180.0)))
            else:
                raise InputError("svg", "a known transform (matrix, translate, scale, rotate, "
                                 "skewX, skewY)", f"{kind}({args})")
        except IndexError:
            raise InputError("svg", "a transform with its arguments", f"{kind}({args})") from None
        matrix = _compose(matrix, m, f"{kind}({args})")
    return matrix


def _compose(outer: np.ndarray, inner: np.ndarray, what: str) -> np.ndarray:
    product = outer @ inner
    if not np.all(np.isfinite(product)):
        raise InputError("svg", "transforms whose product stays within the floating-point "
                         "range", what[:60])
    return product


def _apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ matrix[:2, :2].T + matrix[:2, 2]


def _bezier(points: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points on a Bezier curve of any degree (de Casteljau's polynomial form)."""
    n = len(points) - 1
    t = t[:, None]
    coeffs = [math.comb(n, k) * (1 - t) ** (n - k) * t**k for k in range(n + 1)]
    return sum(c * p for c, p in zip(coeffs, points, strict=True))


def _flatten_bezier(points: np.ndarray, tolerance: float, budget: _Budget) -> np.ndarray:
    """Points of a quadratic or cubic Bezier, within ``tolerance`` of the curve.

    The chord of a parameter step h is within h^2 / 8 * max|B''| of the curve,
    and |B''| <= n (n - 1) * max |second difference of the control points|.
    """
    n = len(points) - 1
    # Halved before differencing and hypot (not a squared norm), so 1e308 does not overflow.
    half = points / 2
    second = half[2:] - 2 * half[1:-1] + half[:-2] if n >= 2 else np.zeros((0, 2))
    bound = 2 * n * (n - 1) * float(np.max(np.hypot(second[:, 0], second[:, 1]),
                                           initial=0.0))
    steps = budget.take(max(1.0, math.ceil(math.sqrt(bound / (8 * tolerance))))
                        if math.isfinite(bound) else math.inf, "a curve")
    t = np.linspace(0.0, 1.0, steps + 1)[1:]
    out = _bezier(points, t)
    out[-1] = points[-1]
    return out


def _largest_singular_value(a: np.ndarray) -> float:
    """sigma_max of a 2 x 2 matrix, scaled first so no entry overflows in the SVD."""
    m = float(np.max(np.abs(a)))
    if m == 0 or not math.isfinite(m):
        return m
    return m * float(np.linalg.svd(a / m, compute_uv=False)[0])


def _arc(p0, rx, ry, phi_deg, large, sweep, p1, matrix, tolerance, budget) -> np.ndarray:
    """An SVG elliptical arc (endpoint form), flattened after ``matrix`` (SVG 1.1 F.6.5).

    Written in the ratios a = x1'/rx, b = y1'/ry (|(a, b)| <= 1 once the radii are
    scaled up, F.6.6) so that no intermediate overflows or divides by zero.
    """
    if p0[0] == p1[0] and p0[1] == p1[1]:
        return np.empty((0, 2))  # F.6.2: identical endpoints, the arc is omitted
    rx, ry = abs(rx), abs(ry)
    if rx == 0 or ry == 0:
        return _apply(matrix, np.array([p1]))  # F.6.2: a zero radius makes a line
    phi = math.radians(math.fmod(phi_deg, 360.0))
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = p0[0] / 2 - p1[0] / 2, p0[1] / 2 - p1[1] / 2  # halves: no overflow
    x1, y1 = c * dx + s * dy, -s * dx + c * dy  # Eq. F.6.5.1
    a, b = x1 / rx, y1 / ry
    lam = math.hypot(a, b)  # sqrt of Lambda, F.6.6.2
    if not math.isfinite(lam):
        raise InputError("svg", "arc radii within the floating-point range of their chord",
                         f"radii {rx:g}, {ry:g}")
    if lam < 1e-100 and not large:
        # Radii over 1e100 chords: the small arc is the chord to far below float precision.
        return _apply(matrix, np.array([p1]))
    if lam >= 1:  # radii too small: scaled up to just reach (F.6.6.3); the centre is the midpoint
        rx, ry, a, b, coef = rx * lam, ry * lam, a / lam, b / lam, 0.0
    else:  # Eq. F.6.5.2, sqrt(num / den) = sqrt(1 / Lambda - 1)
        coef = math.sqrt(max(0.0, (1 / lam - 1) * (1 / lam + 1))) if lam > 0 else math.inf
    if large == sweep:
        coef = -coef
    # Centre in the ellipse's frame over the radii: (cx', cy') = coef (b rx, -a ry).
    u0, v0 = a - coef * b, b + coef * a   # (x1' - cx') / rx, (y1' - cy') / ry
    u1, v1 = -a - coef * b, -b + coef * a  # (-x1' - cx') / rx, (-y1' - cy') / ry
    cx1, cy1 = coef * b * rx, -coef * a * ry
    cx = c * cx1 - s * cy1 + (p0[0] / 2 + p1[0] / 2)  # Eq. F.6.5.3
    cy = s * cx1 + c * cy1 + (p0[1] / 2 + p1[1] / 2)
    t0 = math.atan2(v0, u0)  # Eqs. F.6.5.5-6
    delta = math.atan2(v1, u1) - t0
    if sweep and delta < 0:
        delta += 2 * math.pi
    elif not sweep and delta > 0:
        delta -= 2 * math.pi
    axes = np.array([[c * rx, -s * ry], [s * rx, c * ry]])
    if not (np.all(np.isfinite(axes)) and math.isfinite(cx) and math.isfinite(cy)):
        raise InputError("svg", "an arc within the floating-point range", f"radii {rx:g}, "
                         f"{ry:g}")
    # E''(theta) has length at most the largest singular value of the mapped axes.
    sigma = _largest_singular_value(matrix[:2, :2] @ axes)
    steps = budget.take(max(1.0, math.ceil(abs(delta) * math.sqrt(sigma / (8 * tolerance))))
                        if math.isfinite(sigma) else math.inf, "an arc")
    theta = t0 + delta * np.linspace(0.0, 1.0, steps + 1)[1:]
    local = np.stack([np.cos(theta), np.sin(theta)], axis=1) @ axes.T + [cx, cy]
    out = _apply(matrix, local)
    out[-1] = _apply(matrix, np.array([p1]))[0]
    return out


class _PathData:
    """Cursor over SVG path data; arc flags may be written without separators."""

    def __init__(self, text: str):
        self.text = text
        self.pos = 0

    def _skip(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos] in " \t\r\n,":
            self.pos += 1

    def at_end(self) -> bool:
        self._skip()
        return self.pos >= len(self.text)

    def peek_command(self) -> str | None:
        self._skip()
        if self.pos < len(self.text) and self.text[self.pos] in _COMMANDS:
            return self.text[self.pos]
        return None

    def command(self) -> str:
        cmd = self.peek_command()
        if cmd is None:
            raise self._error("a path command letter")
        self.pos += 1
        return cmd

    def number(self) -> float:
        self._skip()
        match = _NUMBER.match(self.text, self.pos)
        if not match:
            raise self._error("a number")
        self.pos = match.end()
        value = float(match.group(0))
        if not math.isfinite(value):
            raise self._error("a number within the floating-point range")
        return value

    def flag(self) -> bool:
        self._skip()
        if self.pos < len(self.text) and self.text[self.pos] in "01":
            self.pos += 1
            return self.text[self.pos - 1] == "1"
        raise self._error("an arc flag 0 or 1")

    def has_number(self) -> bool:
        self._skip()
        return bool(_NUMBER.match(self.text, self.pos))

    def _error(self, expected: str) -> InputError:
        near = self.text[max(0, self.pos - 10): self.pos + 10]
        return InputError("svg", f"{expected} in path data", f"...{near}...",
                          f"at character {self.pos}")


def _path_polylines(d: str, matrix: np.ndarray, tolerance: float, budget: _Budget
                    ) -> list[np.ndarray]:
    """Flatten SVG path data into device-space polylines, one per subpath."""
    data = _PathData(d)
    subpaths: list[np.ndarray] = []
    current: list[np.ndarray] = []
    pos = np.zeros(2)
    start = np.zeros(2)
    last_ctrl: np.ndarray | None = None
    last_cmd = ""

    def finish(closed: bool) -> None:
        nonlocal current
        if len(current) > 1:
            line = np.vstack(current)
            if closed and not np.array_equal(line[0], line[-1]):
                line = np.vstack([line, line[:1]])
            subpaths.append(line)
        current = []

    def to_device(points) -> np.ndarray:
        points = np.atleast_2d(np.asarray(points, dtype=float))
        budget.take(len(points), "a path")
        return _apply(matrix, points)

    cmd = None
    while not data.at_end():
        if data.peek_command() is not None:
            cmd = data.command()
        elif cmd is None or cmd in "Zz":
            raise data._error("a path command letter")
        rel = cmd.islower()
        op = cmd.upper()
        origin = pos if rel else np.zeros(2)
        if op == "M":
            finish(False)
            pos = origin + [data.number(), data.number()]
            start = pos.copy()
            current = [to_device(pos)]
            cmd = "l" if rel else "L"  # further pairs are implicit line-tos
            last_ctrl = None
        elif op == "Z":
            finish(True)
            pos = start.copy()
            current = [to_device(pos)]
            last_ctrl = None
        elif op in "LHV":
            if op == "L":
                target = origin + [data.number(), data.number()]
            elif op == "H":
                target = np.array([(pos[0] if rel else 0) + data.number(), pos[1]])
            else:
                target = np.array([pos[0], (pos[1] if rel else 0) + data.number()])
            current.append(to_device(target))
            pos = target
            last_ctrl = None
        elif op in "CSQT":
            if op == "C":
                c1 = origin + [data.number(), data.number()]
                c2 = origin + [data.number(), data.number()]
                ctrl = [pos, c1, c2]
            elif op == "S":
                c1 = 2 * pos - last_ctrl if last_ctrl is not None and last_cmd in "CS" else pos
                c2 = origin + [data.number(), data.number()]
                ctrl = [pos, c1, c2]
            elif op == "Q":
                ctrl = [pos, origin + [data.number(), data.number()]]
            else:
                q = 2 * pos - last_ctrl if last_ctrl is not None and last_cmd in "QT" else pos
                ctrl = [pos, q]
            end = origin + [data.number(), data.number()]
            points = _apply(matrix, np.vstack([*ctrl, end]))
            current.append(_flatten_bezier(points, tolerance, budget))
            last_ctrl = np.asarray(ctrl[-1], dtype=float)
            pos = end
        elif op == "A":
            rx, ry, phi = data.number(), data.number(), data.number()
            large, sweep = data.flag(), data.flag()
            end = origin + [data.number(), data.number()]
            arc = _arc(pos, rx, ry, phi, large, sweep, end, matrix, tolerance, budget)
            if len(arc):
                current.append(arc)
            pos = end
            last_ctrl = None
        last_cmd = op
    finish(False)
    return subpaths


def _length(text: str, what: str, percent_of: float | None = None) -> float:
    """An SVG length in pixels: a number with an absolute unit, or a percent of ``percent_of``."""
    match = _LENGTH.fullmatch(text)
    unit = (match.group(2) or "").lower() if match else ""
    if not match or (unit == "%" and percent_of is None):
        raise InputError("svg", f"a length like 640, 640px, 6.5in, 16cm or 50% for {what}",
                         text[:40])
    value = _finite(float(match.group(1)), what)
    return value / 100 * percent_of if unit == "%" else value * _UNITS[unit]


def _viewbox_matrix(root: ET.Element) -> np.ndarray:
    """The viewBox -> viewport transform of the root element, in pixels (SVG 1.1 7.8).

    A ``width`` or ``height`` in percent is taken of the viewBox's own size (the
    file has no viewport of its own); without a viewBox, user units are pixels.
    """
    box = root.get("viewBox")
    if not box:
        return np.eye(3)
    vb = _numbers(box, "viewBox")
    m = np.eye(3)
    if len(vb) != 4 or vb[2] <= 0 or vb[3] <= 0:
        return m
    width = _length(root.get("width") or "100%", "width", vb[2])
    height = _length(root.get("height") or "100%", "height", vb[3])
    if not (width > 0 and height > 0):
        return m
    sx, sy = width / vb[2], height / vb[3]
    words = (root.get("preserveAspectRatio") or "xMidYMid meet").split()
    if words and words[0] == "defer":
        words = words[1:]
    align = words[0] if words else "xMidYMid"
    tx, ty = -vb[0] * sx, -vb[1] * sy
    if align != "none":  # uniform scale, the viewBox aligned in the viewport (7.8)
        scale = max(sx, sy) if len(words) > 1 and words[1] == "slice" else min(sx, sy)
        fx = {"xMin": 0.0, "xMid": 0.5, "xMax": 1.0}.get(align[:4], 0.5)
        fy = {"YMin": 0.0, "YMid": 0.5, "YMax": 1.0}.get(align[4:], 0.5)
        sx = sy = scale
        tx = -vb[0] * scale + fx * (width - vb[2] * scale)
        ty = -vb[1] * scale + fy * (height - vb[3] * scale)
    m[0, 0], m[1, 1], m[0, 2], m[1, 2] = sx, sy, tx, ty
    if not np.all(np.isfinite(m)):
        raise InputError("svg", "a viewBox and size within the floating-point range", box[:40])
    return m


def _role(element: ET.Element) -> str:
    """The element's role: a host role its name starts with (:func:`patina.naming.path_role`,
    the one rule the plug-ins use too), else its name up to its first ``-`` or digit."""
    name = element.get(_INKSCAPE_LABEL) or element.get("id") or ""
    return path_role(name) or re.match(r"[^-0-9]*", name.strip()).group(0).strip().lower()


def _local(tag: object) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""  # comments have no str tag


def _is_file(text: str) -> bool:
    """Whether ``text`` names an existing file (whatever characters, '<' included, it has)."""
    if len(text) > 4096 or "\0" in text or "\n" in text:
        return False
    try:
        return Path(text).is_file()
    except (OSError, ValueError):
        return False


def _document(svg: object) -> ET.Element:
    """The parsed root element of an SVG file, SVG text or SVG bytes."""
    if isinstance(svg, str) and not _is_file(svg):
        text = svg.lstrip("\ufeff \t\r\n")
        if not text.startswith("<"):
            raise InputError("svg", "an SVG file or SVG text", svg, "file not found")
        source: str | bytes = text
    elif isinstance(svg, str | os.PathLike):
        path = Path(svg)
        if not path.is_file():
            raise InputError("svg", "an SVG file or SVG text", str(svg), "file not found")
        try:
            source = path.read_bytes()  # bytes: the parser reads the BOM or encoding declaration
        except OSError as err:
            raise InputError("svg", "a readable SVG file", str(svg), err.strerror) from None
    elif isinstance(svg, bytes):
        source = svg
    else:
        raise InputError("svg", "an SVG file path, SVG text or SVG bytes", svg)
    try:
        return ET.fromstring(source)
    except (ET.ParseError, ValueError, LookupError) as err:
        shown = source[:40] if isinstance(source, str) else str(svg)[:60]
        raise InputError("svg", "well-formed SVG", shown, str(err)) from None


def _element_lines(element: ET.Element, tag: str, matrix: np.ndarray, tolerance: float,
                   budget: _Budget) -> list[np.ndarray]:
    if tag == "path":
        return _path_polylines(element.get("d", ""), matrix, tolerance, budget)
    if tag in ("polyline", "polygon"):
        values = _numbers(element.get("points", ""), f"{tag} points")
        pts = np.array(values[: len(values) // 2 * 2], dtype=float).reshape(-1, 2)
        if tag == "polygon" and len(pts) > 1:
            pts = np.vstack([pts, pts[:1]])
        budget.take(len(pts), f"a {tag}")
        return [_apply(matrix, pts)] if len(pts) > 1 else []
    if tag == "line":
        pts = np.array([[_length(element.get(k) or "0", f"line {k}") for k in pair]
                        for pair in (("x1", "y1"), ("x2", "y2"))])
        budget.take(2, "a line")
        return [_apply(matrix, pts)]
    return []


def read_paths(svg: str | os.PathLike | bytes, *, tolerance: float = 0.25
               ) -> dict[str, list[np.ndarray]]:
    """Control lines from SVG paths, grouped by role.

    Parameters
    ----------
    svg : str, path-like or bytes
        An SVG file (any encoding XML allows: UTF-8, or UTF-16 with its BOM), SVG
        text or SVG bytes. A string naming an existing file is that file, whatever
        characters its name has. ``<path>``, ``<polyline>``, ``<polygon>`` and
        ``<line>`` elements are read with their (nested) ``transform``s and the
        root's ``viewBox``; every path command (M, L, H, V, C, S, Q, T, A, Z and
        relative forms) is supported.
    tolerance : float
        Curves and arcs are flattened so every point of the exact curve lies
        within this many pixels of the polyline.

    Returns
    -------
    dict of str to list of (N, 2) ndarray
        Role -> polylines in pixel coordinates. The role comes from the
        element's ``inkscape:label`` (else its ``id``): a host role (``source``,
        ``terminal``, ``mesh``) the name starts with, as the plug-ins read path
        names (``Source 2``, ``source-2`` and ``sourceline`` are all
        ``source``); otherwise the name lower-cased up to its first ``-`` or
        digit. Unnamed paths have role ``""``. Each subpath is its own polyline; closed ones
        end with their first point.

    Raises
    ------
    InputError
        Not SVG, malformed path data, a number or a result beyond the
        floating-point range, a curve needing more than :data:`MAX_PATH_POINTS`
        points (:data:`MAX_FILE_POINTS` for the file), or no path with a segment.

    Examples
    --------
    >>> from patina import read_paths
    >>> svg = '<svg xmlns="http://www.w3.org/2000/svg"><path id="source-1" d="M0 0 H10"/></svg>'
    >>> read_paths(svg)["source"][0].tolist()
    [[0.0, 0.0], [10.0, 0.0]]
    """
    tolerance = check_number(tolerance, "tolerance", 0, low_open=True)
    root = _document(svg)
    result: dict[str, list[np.ndarray]] = {}
    count = 0
    budget = _Budget()
    top = _viewbox_matrix(root) if _local(root.tag) == "svg" else np.eye(3)
    # Overflow shows as inf and is refused below: NumPy need not warn about it on the way.
    with np.errstate(over="ignore", invalid="ignore"):
        stack = [(root, top)]  # depth-first in document order, without recursion
        while stack:
            element, matrix = stack.pop()
            matrix = _compose(matrix, _parse_transform(element.get("transform")),
                              element.get("transform") or "")
            tag = _local(element.tag)
            budget.start_path()
            lines = _element_lines(element, tag, matrix, tolerance, budget)
            for line in lines:
                if not np.all(np.isfinite(line)):
                    raise InputError("svg", "coordinates within the floating-point range after "
                                     "transforms", f"a {tag} of {_role(element) or 'no'} role")
            count += len(lines)
            if count > MAX_LINES:
                raise InputError("svg", f"at most {MAX_LINES:,} lines (paths and subpaths; "
                                 "patina.inputs.svg.MAX_LINES)", f"more than {MAX_LINES:,}",
                                 "join or remove paths")
            if lines:
                result.setdefault(_role(element), []).extend(lines)
            if tag not in _SKIPPED:
                stack.extend((child, matrix) for child in reversed(element))
    if not result:
        raise InputError("svg", "at least one path with a segment", str(svg)[:60].strip())
    return result
