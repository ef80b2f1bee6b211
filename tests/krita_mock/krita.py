"""A stand-in for Krita's ``krita`` module: the subset of libkis the Patina adapter calls.

Only what ``plugins/krita/patina_krita/adapter.py`` uses, behaving as Krita 5.2.9
does where the adapter depends on it (checked by the real-host tests):
``pixelData`` is row-major over the requested rectangle, U8 and U16 RGBA stored
as B, G, R, A and F16 and F32 as R, G, B, A; ``createDocument`` with an empty
profile gives the sRGB curve at U8 and the linear ``g10`` profile at the other
depths; ``setColorSpace`` converts every layer; shapes carry their own
transform in ``toSvg()`` and their parents' in ``absoluteTransformation()``.
The tests put this folder on ``sys.path`` so ``import krita`` finds it.
"""

from __future__ import annotations

import itertools
import uuid

import numpy as np

SRGB = "sRGB-elle-V2-srgbtrc.icc"
LINEAR = "sRGB-elle-V2-g10.icc"
DTYPES = {"U8": np.uint8, "U16": np.uint16, "F16": np.float16, "F32": np.float32}
CHANNELS = {"RGBA": 4, "GRAYA": 2}


def _decode(data: bytes, space, shape) -> np.ndarray:
    """Stored bytes -> sRGB-encoded float RGBA (what Krita's colour management would give)."""
    model, depth, profile = space
    h, w = shape
    values = np.frombuffer(data, DTYPES[depth]).reshape(h, w, CHANNELS[model]).astype(np.float64)
    if depth in ("U8", "U16"):
        values = values / np.iinfo(DTYPES[depth]).max
        if model == "RGBA":
            values = values[..., [2, 1, 0, 3]]
    if model == "GRAYA":
        values = np.concatenate([np.repeat(values[..., :1], 3, axis=2), values[..., 1:]], 2)
    if profile == LINEAR:
        c = np.clip(values[..., :3], 0, 1)
        values[..., :3] = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
    return values


def _encode(rgba: np.ndarray, space) -> bytes:
    model, depth, profile = space
    values = rgba.copy()
    if profile == LINEAR:
        c = np.clip(values[..., :3], 0, 1)
        values[..., :3] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    if model == "GRAYA":
        values = np.concatenate([values[..., :3] @ [0.2126, 0.7152, 0.0722], values[..., 3]],
                                axis=-1).reshape(*values.shape[:2], 2)
    if depth in ("U8", "U16"):
        if model == "RGBA":
            values = values[..., [2, 1, 0, 3]]
        top = np.iinfo(DTYPES[depth]).max
        return np.round(np.clip(values, 0, 1) * top).astype(DTYPES[depth]).tobytes()
    return values.astype(DTYPES[depth]).tobytes()


class QUuid:
    def __init__(self):
        self._id = uuid.uuid4()

    def toString(self) -> str:
        return "{" + str(self._id) + "}"


class QTransform:
    """An affine map p' = p M (Qt's row-vector convention), M = [[m11 m12] [m21 m22] [dx dy]]."""

    def __init__(self, m11=1.0, m12=0.0, m21=0.0, m22=1.0, dx=0.0, dy=0.0):
        self.matrix = np.array([[m11, m12, 0], [m21, m22, 0], [dx, dy, 1]], float)

    def m11(self):
        return self.matrix[0, 0]

    def m12(self):
        return self.matrix[0, 1]

    def m21(self):
        return self.matrix[1, 0]

    def m22(self):
        return self.matrix[1, 1]

    def dx(self):
        return self.matrix[2, 0]

    def dy(self):
        return self.matrix[2, 1]

    def __mul__(self, other: QTransform) -> QTransform:
        out = QTransform()
        out.matrix = self.matrix @ other.matrix
        return out

    def inverted(self):
        out = QTransform()
        out.matrix = np.linalg.inv(self.matrix)
        return out, True


class QRect:
    def __init__(self, x, y, w, h):
        self._rect = (int(x), int(y), int(w), int(h))

    def x(self):
        return self._rect[0]

    def y(self):
        return self._rect[1]

    def width(self):
        return self._rect[2]

    def height(self):
        return self._rect[3]


class Shape:
    def __init__(self, name, d, own: QTransform, parents: QTransform):
        self._name, self._d, self._own, self._parents = name, d, own, parents

    def name(self):
        return self._name

    def type(self):
        return "KoPathShape"

    def transformation(self):
        return self._own

    def absoluteTransformation(self):
        return self._own * self._parents

    def toSvg(self):
        m = self._own
        return (f'<path id="{self._name}" transform="matrix({m.m11()} {m.m12()} {m.m21()} '
                f'{m.m22()} {m.dx()} {m.dy()})" sodipodi:nodetypes="cc" d="{self._d}"/>')


class _InSpace:
    """Krita's colour-space accessors of nodes and documents (``space``: model, depth, profile)."""

    space: tuple[str, str, str]

    def colorModel(self):
        return self.space[0]

    def colorDepth(self):
        return self.space[1]

    def colorProfile(self):
        return self.space[2]


class Node(_InSpace):
    def __init__(self, document, name, kind, space):
        self.document, self._name, self._type, self.space = document, name, kind, space
        self._id, self._children, self._parent = QUuid(), [], None
        self.blending, self.alpha, self.visible = "normal", 255, True
        self._shapes: list[Shape] = []
        h, w = document.height(), document.width()
        self.data = _encode(np.zeros((h, w, 4)), space)

    def name(self):
        return self._name

    def setName(self, name):
        self._name = name

    def type(self):
        return self._type

    def uniqueId(self):
        return self._id

    def _check(self, x, y, w, h):
        if (x, y, w, h) != (0, 0, self.document.width(), self.document.height()):
            raise NotImplementedError("the mock writes whole canvases")

    def _read(self, x, y, w, h):
        """Krita reads any rectangle inside the canvas; the mock too."""
        full = np.frombuffer(self.data, DTYPES[self.space[1]]).reshape(
            self.document.height(), self.document.width(), -1)
        return np.ascontiguousarray(full[y:y + h, x:x + w]).tobytes()

    def pixelData(self, x, y, w, h):
        return self._read(x, y, w, h) if self._type == "paintlayer" else b""

    def projectionPixelData(self, x, y, w, h):
        return self._read(x, y, w, h)

    def setPixelData(self, data, x, y, w, h):
        self._check(x, y, w, h)
        if len(data) != len(self.data):
            raise ValueError("setPixelData: wrong size")
        self.data = bytes(data)

    def childNodes(self):
        return list(self._children)

    def parentNode(self):
        return self._parent

    def addChildNode(self, child, above):
        index = 0 if above is None else self._children.index(above) + 1
        self._children.insert(index, child)
        child._parent = self
        self.document.history.append(("add", child))
        return True

    def setChildNodes(self, nodes):
        """Replaces the children; not an undo step (Krita's image->addNode, no command)."""
        self._children = list(nodes)
        for child in nodes:
            child._parent = self
        return True

    def remove(self):
        self._parent._children.remove(self)
        self.document.history.append(("remove", self))
        self._parent = None
        return True

    def blendingMode(self):
        return self.blending

    def setBlendingMode(self, mode):
        self.blending = mode

    def opacity(self):
        return self.alpha

    def setOpacity(self, value):
        self.alpha = max(0, min(255, int(value)))

    def bounds(self):
        """The bounding rectangle of the non-transparent pixels (Krita's exactBounds)."""
        alpha = _decode(self.data, self.space, (self.document.height(),
                                                self.document.width()))[..., 3]
        ys, xs = np.nonzero(alpha > 0)
        if not len(xs):
            return QRect(0, 0, 0, 0)
        return QRect(xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)

    def shapes(self):
        return list(self._shapes)

    def thumbnail(self, w, h):
        """A QImage-like reduction of the layer (its stored bytes, every n-th pixel)."""
        full = np.frombuffer(self.data, DTYPES[self.space[1]]).reshape(
            self.document.height(), self.document.width(), -1)
        step = max(1, -(-max(full.shape[:2]) // max(w, h)))
        return _Image(np.ascontiguousarray(full[::step, ::step]).tobytes())

    def add_path(self, name, d, own=None, parents=None):
        """Mock only: a path shape in points (as drawn in the vector layer)."""
        self._shapes.append(Shape(name, d, own or QTransform(), parents or QTransform()))


class _Bits(bytes):
    """sip.voidptr's part the adapter uses: a size to set, then bytes()."""

    def setsize(self, size):
        pass


class _Image:
    """QImage's part the adapter uses (constBits, sizeInBytes)."""

    def __init__(self, data: bytes):
        self._data = data

    def constBits(self):
        return _Bits(self._data)

    def sizeInBytes(self):
        return len(self._data)


class Selection:
    def __init__(self):
        self.mask = None

    def select(self, x, y, w, h, value):
        self.mask[y:y + h, x:x + w] = value

    def pixelData(self, x, y, w, h):
        return self.mask[y:y + h, x:x + w].astype(np.uint8).tobytes()

    def setPixelData(self, data, x, y, w, h):
        self.mask = np.frombuffer(bytes(data), np.uint8).reshape(h, w).copy()


class Document(_InSpace):
    def __init__(self, w, h, name, model, depth, profile, res):
        self._w, self._h, self._name, self.res = w, h, name, res
        self.space = (model, depth, profile or (SRGB if depth == "U8" else LINEAR))
        self.history: list = []
        self._selection = None
        self.annotations: dict[str, tuple[str, bytes]] = {}
        self.root = Node(self, "root", "grouplayer", self.space)
        self.root.addChildNode(Node(self, "Background", "paintlayer", self.space), None)
        self.history.clear()
        self.closed = False

    def width(self):
        return self._w

    def height(self):
        return self._h

    def resolution(self):
        return int(self.res)

    def xRes(self):
        return self.res

    def yRes(self):
        return self.res

    def rootNode(self):
        return self.root

    def activeNode(self):  # none without a view, as in Krita
        return None

    def nodeByName(self, name):
        def walk(node):
            for child in node.childNodes():
                yield child
                yield from walk(child)

        return next((n for n in walk(self.root) if n.name() == name), None)

    def createNode(self, name, kind):
        return Node(self, name, kind, self.space)

    def createVectorLayer(self, name):
        return Node(self, name, "vectorlayer", self.space)

    def createGroupLayer(self, name):
        return Node(self, name, "grouplayer", self.space)

    def selection(self):
        return self._selection

    def setSelection(self, selection):
        self._selection = selection

    def setColorSpace(self, model, depth, profile):
        target = (model, depth, profile)
        for node in itertools.chain([self.root], _walk(self.root)):
            rgba = _decode(node.data, node.space, (self._h, self._w))
            node.space, node.data = target, _encode(rgba, target)
        self.space = target
        self.history.append(("convert", target))
        return True

    def annotationTypes(self):
        return list(self.annotations)

    def annotation(self, key):
        return self.annotations[key][1]

    def setAnnotation(self, key, description, data):
        self.annotations[key] = (description, bytes(data))

    def waitForDone(self):
        pass

    def refreshProjection(self):
        pass

    def close(self):
        self.closed = True
        Krita.instance().documents_.remove(self)
        return True


def _walk(node):
    for child in node.childNodes():
        yield child
        yield from _walk(child)


class Krita:
    _instance = None

    def __init__(self):
        self.documents_: list[Document] = []

    @classmethod
    def instance(cls):
        if cls._instance is None:
            cls._instance = cls()
        return cls._instance

    def createDocument(self, w, h, name, model, depth, profile, res):
        doc = Document(w, h, name, model, depth, profile, res)
        self.documents_.append(doc)
        return doc

    def activeDocument(self):
        return None

    def documents(self):
        return list(self.documents_)


def new_selection(document) -> Selection:
    """Mock only: an empty selection of the document's size."""
    selection = Selection()
    selection.mask = np.zeros((document.height(), document.width()), np.uint8)
    return selection
