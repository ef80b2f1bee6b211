"""Gimp 3.0: images, layers, paths, the selection, procedures, progress and undo groups.

Pixels are real: each drawable stores H x W x C values quantised to the image's
precision (linear light for linear precisions), read and written through
:class:`Gegl.Buffer` in babl format names. Mock-only helpers start with ``mock_``.
"""

from __future__ import annotations

import enum
import itertools
import sys

import numpy as np

from . import Gegl, GLib

# --------------------------------------------------------------------------
# Enumerations


class RunMode(enum.Enum):
    INTERACTIVE = 0
    NONINTERACTIVE = 1
    WITH_LAST_VALS = 2


class PDBProcType(enum.Enum):
    INTERNAL = 0
    PLUGIN = 1


class ProcedureSensitivityMask(enum.IntFlag):
    DRAWABLE = 1
    DRAWABLES = 2


class PDBStatusType(enum.Enum):
    EXECUTION_ERROR = 0
    CALLING_ERROR = 1
    PASS_THROUGH = 2
    SUCCESS = 3
    CANCEL = 4

    @property
    def value_nick(self) -> str:
        return self.name.lower().replace("_", "-")


PARASITE_PERSISTENT = 1
PARASITE_UNDOABLE = 2


class Parasite:
    def __init__(self, name: str, flags: int, data: list[int]):
        self.name, self.flags, self._data = name, flags, list(data)

    @classmethod
    def new(cls, name: str, flags: int, data: list[int]) -> Parasite:
        if any(not -128 <= v <= 127 for v in data):
            raise OverflowError("parasite data are signed bytes in the bindings")
        return cls(name, flags, data)

    def get_name(self) -> str:
        return self.name

    def get_data(self) -> list[int]:
        return list(self._data)


class ImageBaseType(enum.Enum):
    RGB = 0


class ImageType(enum.Enum):
    RGB_IMAGE = 0
    RGBA_IMAGE = 1


class _Nicked(enum.Enum):
    @property
    def value_nick(self) -> str:
        return self.name.lower().replace("_", "-")


class LayerMode(_Nicked):
    NORMAL = 28
    MULTIPLY = 30


class LayerColorSpace(_Nicked):
    AUTO = 0
    RGB_LINEAR = 1
    RGB_PERCEPTUAL = 2


class ChannelOps(enum.Enum):
    ADD = 0
    SUBTRACT = 1
    REPLACE = 2
    INTERSECT = 3


class PathStrokeType(enum.Enum):
    BEZIER = 0


class Precision(enum.Enum):
    U8_LINEAR, U8_NON_LINEAR, U8_PERCEPTUAL = 100, 150, 175
    U16_LINEAR, U16_NON_LINEAR, U16_PERCEPTUAL = 200, 250, 275
    U32_LINEAR, U32_NON_LINEAR, U32_PERCEPTUAL = 300, 350, 375
    HALF_LINEAR, HALF_NON_LINEAR, HALF_PERCEPTUAL = 500, 550, 575
    FLOAT_LINEAR, FLOAT_NON_LINEAR, FLOAT_PERCEPTUAL = 600, 650, 675
    DOUBLE_LINEAR, DOUBLE_NON_LINEAR, DOUBLE_PERCEPTUAL = 700, 750, 775

    @property
    def linear(self) -> bool:
        return self.name.endswith("_LINEAR") and not self.name.endswith("NON_LINEAR")

    def quantise(self, values: np.ndarray) -> np.ndarray:
        """Values as this precision stores them (integers clip to [0, 1])."""
        kind = self.name.split("_")[0]
        if kind in ("U8", "U16", "U32"):
            top = {"U8": 255.0, "U16": 65535.0, "U32": 4294967295.0}[kind]
            return np.round(np.clip(values, 0.0, 1.0) * top) / top
        if kind == "HALF":
            return values.astype(np.float16).astype(np.float64)
        if kind == "FLOAT":
            return values.astype(np.float32).astype(np.float64)
        return values.astype(np.float64)


# --------------------------------------------------------------------------
# Items: layers, the selection, paths

_IMAGES: list[Image] = []
_IDS = itertools.count(1)


class Drawable:
    """Pixels of ``image``'s precision; ``_data`` H x W x C float64, as stored."""

    _mask = False

    def __init__(self, image: Image, name: str, width: int, height: int, channels: int):
        self.image, self._name = image, name
        self._data = np.zeros((height, width, channels))
        self._x = self._y = 0
        self._visible = True
        self._id = next(_IDS)

    # storage
    @property
    def _linear(self) -> bool:
        return self.image._precision.linear and not self._mask

    def _store(self, values: np.ndarray) -> np.ndarray:
        return self.image._precision.quantise(values)

    def get_buffer(self) -> Gegl.Buffer:
        return Gegl.Buffer(self)

    def get_shadow_buffer(self) -> Gegl.Buffer:
        self._shadow = np.zeros_like(self._data)
        return Gegl.Buffer(self, self._shadow)

    def merge_shadow(self, push_undo: bool) -> None:
        if push_undo:
            self.image._undoable()
        self._data = self._shadow.copy()

    def update(self, x: int, y: int, width: int, height: int) -> None:
        pass

    # geometry and names
    def get_width(self) -> int:
        return self._data.shape[1]

    def get_height(self) -> int:
        return self._data.shape[0]

    def has_alpha(self) -> bool:
        return self._data.shape[2] in (2, 4)

    def get_offsets(self) -> tuple[bool, int, int]:
        return True, self._x, self._y

    def set_offsets(self, x: int, y: int) -> None:
        self.image._undoable()
        self._x, self._y = int(x), int(y)

    def get_name(self) -> str:
        return self._name

    def set_name(self, name: str) -> bool:
        self._name = name
        return True

    def get_image(self) -> Image:
        return self.image

    def set_visible(self, visible: bool) -> None:
        self._visible = bool(visible)

    def get_visible(self) -> bool:
        return self._visible

    def get_thumbnail_data(self, width: int, height: int) -> tuple[GLib.Bytes, int, int, int]:
        """(bytes, width, height, bytes per pixel) of a nearest-neighbour reduction to at most
        ``width`` x ``height``, 8 bits per channel, as GIMP gives a layer's preview."""
        h, w, c = self._data.shape
        scale = min(1.0, width / w, height / h)
        rows = (np.arange(max(1, round(h * scale))) / scale).astype(int)
        cols = (np.arange(max(1, round(w * scale))) / scale).astype(int)
        small = np.clip(np.round(self._data[rows][:, cols] * 255), 0, 255).astype(np.uint8)
        return GLib.Bytes.new(small.tobytes()), small.shape[1], small.shape[0], c

    def get_id(self) -> int:
        return self._id


class Layer(Drawable):
    def __init__(self, image, name, width, height, kind, opacity, mode):
        super().__init__(image, name, width, height, 4 if kind == ImageType.RGBA_IMAGE else 3)
        self._opacity, self._mode = float(opacity), mode
        # GIMP 3's defaults for a new layer: composited in linear light
        self._composite = self._blend = LayerColorSpace.RGB_LINEAR

    def get_opacity(self) -> float:
        return self._opacity

    def get_mode(self) -> LayerMode:
        return self._mode

    def set_composite_space(self, space: LayerColorSpace) -> None:
        self._composite = space

    def get_composite_space(self) -> LayerColorSpace:
        return self._composite

    def set_blend_space(self, space: LayerColorSpace) -> None:
        self._blend = space

    def get_blend_space(self) -> LayerColorSpace:
        return self._blend

    def _copy(self, image: Image) -> Layer:
        copy = Layer(image, self._name, self.get_width(), self.get_height(),
                     ImageType.RGBA_IMAGE if self.has_alpha() else ImageType.RGB_IMAGE,
                     self._opacity, self._mode)
        copy._data, copy._x, copy._y = self._data.copy(), self._x, self._y
        copy._visible, copy._composite, copy._blend = self._visible, self._composite, self._blend
        return copy

    def _rgba(self) -> np.ndarray:
        """sRGB-encoded RGBA of the layer (as babl reads "R'G'B'A float")."""
        data = Gegl.Buffer(self).get(Gegl.Rectangle.new(0, 0, self.get_width(),
                                                        self.get_height()),
                                     1.0, "R'G'B'A double", Gegl.AbyssPolicy.NONE)
        return np.frombuffer(data, np.float64).reshape(self.get_height(), self.get_width(), 4)

    @classmethod
    def new(cls, image: Image, name: str, width: int, height: int, kind: ImageType,
            opacity: float, mode: LayerMode) -> Layer:
        return cls(image, name, width, height, kind, opacity, mode)

    def get_parent(self) -> None:
        return None  # the mock has no layer groups

    def is_group(self) -> bool:
        return False

    def get_children(self) -> list:
        return []


class Channel(Drawable):
    _mask = True  # coverage, not light: never linearised


class Selection:
    @staticmethod
    def is_empty(image: Image) -> bool:
        return not np.any(image._selection._data > 0)

    @staticmethod
    def bounds(image: Image) -> tuple[bool, int, int, int, int]:
        """(non-empty, x1, y1, x2, y2) of the selection (the whole image when empty)."""
        ys, xs = np.nonzero(image._selection._data[:, :, 0] > 0)
        if not len(ys):
            h, w = image._selection._data.shape[:2]
            return False, 0, 0, w, h
        return True, int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


class Path:
    """Strokes of straight segments (move-to, line-to), in image pixels."""

    def __init__(self, image: Image, name: str):
        self.image, self._name, self._strokes = image, name, {}
        self._visible = False
        self._id = next(_IDS)

    @classmethod
    def new(cls, image: Image, name: str) -> Path:
        return cls(image, name)

    def get_name(self) -> str:
        return self._name

    def get_image(self) -> Image:
        return self.image

    def get_id(self) -> int:
        return self._id

    def set_visible(self, visible: bool) -> None:
        self._visible = bool(visible)

    def bezier_stroke_new_moveto(self, x: float, y: float) -> int:
        stroke = len(self._strokes) + 1
        self._strokes[stroke] = ([(float(x), float(y))], False)
        return stroke

    def bezier_stroke_lineto(self, stroke: int, x: float, y: float) -> None:
        self._strokes[stroke][0].append((float(x), float(y)))

    def stroke_close(self, stroke: int) -> None:
        self._strokes[stroke] = (self._strokes[stroke][0], True)

    def get_strokes(self) -> list[int]:
        return list(self._strokes)

    def stroke_get_points(self, stroke: int) -> tuple[PathStrokeType, list[float], bool]:
        """Anchors with their (here coincident) handles: in-handle, anchor, out-handle."""
        anchors, closed = self._strokes[stroke]
        return PathStrokeType.BEZIER, [c for p in anchors for _ in range(3) for c in p], closed

    def stroke_interpolate(self, stroke: int, precision: float) -> tuple[list[float], bool]:
        """Points along the stroke at most ``precision`` apart (its anchors included)."""
        anchors, closed = self._strokes[stroke]
        points = [anchors[0]]
        for (x0, y0), (x1, y1) in itertools.pairwise(anchors):
            n = max(1, int(np.ceil(np.hypot(x1 - x0, y1 - y0) / precision)))
            points += [(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n) for k in range(1, n + 1)]
        return [c for p in points for c in p], closed


# --------------------------------------------------------------------------
# Images, with undo groups


class Image:
    def __init__(self, width: int, height: int, base: ImageBaseType):
        self._width, self._height = width, height
        self._precision = Precision.U8_NON_LINEAR
        self._layers: list[Layer] = []
        self._paths: list[Path] = []
        self._selection = Channel(self, "selection", width, height, 1)
        self._selected: list[Layer] = []
        self._undo: list[dict] = []
        self._group_depth = 0
        self._parasites: dict[str, Parasite] = {}
        self._id = next(_IDS)
        _IMAGES.append(self)

    def get_id(self) -> int:
        return self._id

    def duplicate(self) -> Image:
        copy = Image(self._width, self._height, ImageBaseType.RGB)
        copy._precision = self._precision
        copy._layers = [la._copy(copy) for la in self._layers]
        copy._selection._data = self._selection._data.copy()
        copy._parasites = dict(self._parasites)
        return copy

    def flatten(self) -> Layer:
        """Composite the visible layers, bottom first, over white (the background colour).

        Normal and multiply modes at the layer's opacity, in its composite space
        (multiply's product in its blend space): what GIMP's flatten gives for them.
        """
        out = np.ones((self._height, self._width, 3))  # sRGB-encoded
        for layer in reversed([la for la in self._layers if la._visible]):
            rgba = layer._rgba()
            region = np.zeros((self._height, self._width, 4))
            Gegl._copy(rgba, region, -layer._x, -layer._y)
            color, alpha = region[..., :3], region[..., 3:] * layer._opacity / 100.0
            linear = layer._composite == LayerColorSpace.RGB_LINEAR
            below = Gegl.to_linear(out) if linear else out
            top = Gegl.to_linear(color) if linear else color
            if layer._mode == LayerMode.MULTIPLY:
                blend_linear = layer._blend == LayerColorSpace.RGB_LINEAR
                if blend_linear == linear:
                    top = below * top
                else:
                    raise NotImplementedError("the mock blends multiply in its composite space")
            mixed = below * (1 - alpha) + top * alpha
            out = Gegl.to_nonlinear(mixed) if linear else mixed
        flat = Layer(self, "flattened", self._width, self._height, ImageType.RGB_IMAGE, 100.0,
                     LayerMode.NORMAL)
        self._undoable()
        self._layers = [flat]
        Gegl.Buffer(flat).set(Gegl.Rectangle.new(0, 0, self._width, self._height),
                              "R'G'B' double", np.ascontiguousarray(out).tobytes())
        return flat

    def attach_parasite(self, parasite: Parasite) -> None:
        if parasite.flags & PARASITE_UNDOABLE:
            self._undoable()
        self._parasites[parasite.name] = parasite

    def get_parasite(self, name: str) -> Parasite | None:
        return self._parasites.get(name)

    @classmethod
    def new(cls, width: int, height: int, base: ImageBaseType) -> Image:
        return cls(width, height, base)

    def delete(self) -> None:
        _IMAGES.remove(self)

    def get_width(self) -> int:
        return self._width

    def get_height(self) -> int:
        return self._height

    def get_precision(self) -> Precision:
        return self._precision

    def get_color_profile(self):
        return None  # GIMP's built-in sRGB (the mock has no other profile)

    def convert_precision(self, precision: Precision) -> None:
        """Re-store every drawable at ``precision`` (through non-linear values)."""
        self._undoable()
        for item in [*self._layers, self._selection]:
            values = item._data.copy()
            if item._linear:
                values[..., :3] = Gegl.to_nonlinear(values[..., :3])
            self._precision = precision
            if item._linear:
                values[..., :3] = Gegl.to_linear(values[..., :3])
            item._data = precision.quantise(values)
        self._precision = precision

    # layers
    def insert_layer(self, layer: Layer, parent, position: int) -> None:
        self._undoable()
        self._layers.insert(max(0, position), layer)

    def remove_layer(self, layer: Layer) -> None:
        self._undoable()
        self._layers.remove(layer)

    def get_layers(self) -> list[Layer]:
        return list(self._layers)

    def get_item_position(self, item) -> int:
        return (self._layers if isinstance(item, Layer) else self._paths).index(item)

    def set_selected_layers(self, layers: list[Layer]) -> None:
        self._selected = list(layers)

    def get_selected_layers(self) -> list[Layer]:
        return list(self._selected)

    def get_channels(self) -> list:
        return []

    # paths
    def insert_path(self, path: Path, parent, position: int) -> None:
        self._undoable()
        self._paths.insert(max(0, position), path)

    def remove_path(self, path: Path) -> None:
        self._undoable()
        self._paths.remove(path)

    def get_paths(self) -> list[Path]:
        return list(self._paths)

    # the selection
    def get_selection(self) -> Channel:
        return self._selection

    def select_rectangle(self, operation: ChannelOps, x: int, y: int, w: int, h: int) -> None:
        if operation != ChannelOps.REPLACE:
            raise NotImplementedError("the mock replaces the selection only")
        self._undoable()
        mask = np.zeros((self._height, self._width, 1))
        mask[max(0, y):max(0, y + h), max(0, x):max(0, x + w)] = 1.0
        self._selection._data = mask

    # undo: each change outside a group is one step, a group is one step
    def undo_group_start(self) -> bool:
        if self._group_depth == 0:
            self._undo.append(self._snapshot())
        self._group_depth += 1
        return True

    def undo_group_end(self) -> bool:
        if self._group_depth == 0:
            raise RuntimeError("undo_group_end without undo_group_start (inconsistent state)")
        self._group_depth -= 1
        return True

    def _undoable(self) -> None:
        if self._group_depth == 0:
            self._undo.append(self._snapshot())

    def _snapshot(self) -> dict:
        return {"layers": [(la, la._data.copy(), la._x, la._y) for la in self._layers],
                "paths": list(self._paths), "selection": self._selection._data.copy(),
                "precision": self._precision, "parasites": dict(self._parasites)}

    def mock_undo_steps(self) -> int:
        """How many steps Edit > Undo could take back."""
        return len(self._undo)

    def mock_undo(self) -> None:
        """Edit > Undo: take back the last step."""
        state = self._undo.pop()
        self._layers = [la for la, *_ in state["layers"]]
        for layer, data, x, y in state["layers"]:
            layer._data, layer._x, layer._y = data, x, y
        self._paths = state["paths"]
        self._selection._data = state["selection"]
        self._precision = state["precision"]
        self._parasites = state["parasites"]


def get_images() -> list[Image]:
    return list(_IMAGES)


class Display:
    @classmethod
    def new(cls, image: Image) -> Display:
        return cls()


def displays_flush() -> None:
    pass


# --------------------------------------------------------------------------
# Progress

PROGRESS: list[tuple[str, object]] = []  # every call, for tests


def progress_init(text: str) -> None:
    PROGRESS.append(("init", text))


def progress_set_text(text: str) -> None:
    PROGRESS.append(("text", text))


def progress_update(fraction: float) -> None:
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"progress {fraction} outside [0, 1]")
    PROGRESS.append(("update", fraction))


def progress_end() -> None:
    PROGRESS.append(("end", None))


# --------------------------------------------------------------------------
# Procedures, their arguments and return values


class Choice:
    def __init__(self):
        self.nicks: list[str] = []

    @classmethod
    def new(cls) -> Choice:
        return cls()

    def add(self, nick: str, id_: int, label: str, help_: str) -> None:
        self.nicks.append(nick)


class ValueArray:
    def __init__(self, values: list):
        self._values = values

    def index(self, i: int):
        return self._values[i]

    def length(self) -> int:
        return len(self._values)


class ProcedureConfig:
    """A procedure's arguments as properties (``run-mode``, ``image``, ``drawables`` too)."""

    def __init__(self, procedure: ImageProcedure):
        self.procedure = procedure
        self._values = {"run-mode": RunMode.NONINTERACTIVE, "image": None, "drawables": []}
        self._notify: list = []
        for name, (kind, default, _) in procedure.arguments.items():
            self._values[name] = default.duplicate() if kind == "color" else default

    def set_property(self, name: str, value) -> None:
        if name not in self._values:
            raise TypeError(f"object of type 'GimpProcedureConfig' does not have property "
                            f"'{name}'")
        if name in self.procedure.arguments:
            self.procedure.arguments[name][2](value)
        self._values[name] = value
        for handler in self._notify:
            handler(self, name)

    def connect(self, signal: str, handler) -> int:
        # GObject's "notify": called with (config, pspec) after a property changes.
        if signal != "notify":
            raise TypeError(f"unknown signal name: {signal}")
        self._notify.append(handler)
        return id(handler)

    def disconnect(self, handler_id: int) -> None:
        self._notify = [h for h in self._notify if id(h) != handler_id]

    def get_property(self, name: str):
        return self._values[name]

    def set_core_object_array(self, name: str, values: list) -> None:
        self.set_property(name, list(values))


class ImageProcedure:
    def __init__(self, plugin, name: str, proc_type: PDBProcType, run_func, run_data):
        self.plugin, self._name, self._run, self._data = plugin, name, run_func, run_data
        self.arguments: dict[str, tuple[str, object, object]] = {}
        self.labels: dict[str, str] = {}  # each argument's nick: its label in the dialog
        self.menu_label, self.menu_paths, self.image_types = "", [], ""
        self.documentation: tuple[str, str, str] = ("", "", "")

    @classmethod
    def new(cls, plugin, name, proc_type, run_func, run_data) -> ImageProcedure:
        return cls(plugin, name, proc_type, run_func, run_data)

    def get_name(self) -> str:
        return self._name

    def set_image_types(self, types: str) -> None:
        self.image_types = types

    def set_sensitivity_mask(self, mask) -> None:
        pass

    def set_menu_label(self, label: str) -> None:
        self.menu_label = label

    def add_menu_path(self, path: str) -> None:
        self.menu_paths.append(path)

    def set_documentation(self, blurb: str, help_: str, help_id: str) -> None:
        self.documentation = (blurb, help_, help_id)

    def set_attribution(self, authors: str, copyright_: str, date: str) -> None:
        pass

    def _add(self, name: str, nick: str, kind: str, default, check) -> None:
        if name in self.arguments:
            raise ValueError(f"argument {name!r} added twice")
        check(default)
        self.arguments[name] = (kind, default, check)
        self.labels[name] = nick

    def add_double_argument(self, name, nick, blurb, low, high, default, flags) -> None:
        self._add(name, nick, "double", float(default), _range(name, low, high, float))

    def add_int_argument(self, name, nick, blurb, low, high, default, flags) -> None:
        self._add(name, nick, "int", int(default), _range(name, low, high, int))

    def add_boolean_argument(self, name, nick, blurb, default, flags) -> None:
        self._add(name, nick, "boolean", bool(default), _kind(name, bool))

    def add_string_argument(self, name, nick, blurb, default, flags) -> None:
        self._add(name, nick, "string", default, _kind(name, str))

    def add_choice_argument(self, name, nick, blurb, choice: Choice, default, flags) -> None:
        def check(value):
            if value not in choice.nicks:
                raise ValueError(f"{name}: {value!r} is not one of {choice.nicks}")
        self._add(name, nick, "choice", default, check)

    def add_color_argument(self, name, nick, blurb, has_alpha, default, flags) -> None:
        self._add(name, nick, "color", default, _kind(name, Gegl.Color))

    def add_layer_argument(self, name, nick, blurb, none_ok, flags) -> None:
        self._add(name, nick, "layer", None, _item(name, Layer, none_ok))

    def add_path_argument(self, name, nick, blurb, none_ok, flags) -> None:
        self._add(name, nick, "path", None, _item(name, Path, none_ok))

    def create_config(self) -> ProcedureConfig:
        return ProcedureConfig(self)

    def run(self, config: ProcedureConfig) -> ValueArray:
        """Run as GIMP does: the plug-in's run function with the config's image and drawables."""
        return self._run(self, config.get_property("run-mode"), config.get_property("image"),
                         config.get_property("drawables"), config, self._data)

    def new_return_values(self, status: PDBStatusType, error: GLib.Error) -> ValueArray:
        message = getattr(error, "message", "")
        return ValueArray([status, message] if status != PDBStatusType.SUCCESS and message
                          else [status])


def _range(name, low, high, kind):
    def check(value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{name}: expected a number, got {value!r}")
        if kind is int and value != int(value):
            raise TypeError(f"{name}: expected an integer, got {value!r}")
        if not low <= value <= high:
            raise ValueError(f"{name}: {value} outside [{low}, {high}]")
    return check


def _kind(name, kind):
    def check(value):
        if not isinstance(value, kind):
            raise TypeError(f"{name}: expected {kind.__name__}, got {value!r}")
    return check


def _item(name, kind, none_ok):
    """A layer or path argument: an item of that type, or None where ``none_ok``."""
    def check(value):
        if value is None and none_ok:
            return
        if not isinstance(value, kind):
            raise TypeError(f"{name}: expected a {kind.__name__}, got {value!r}")
    return check


# --------------------------------------------------------------------------
# Plug-ins and the PDB


class PlugIn:
    """Base of a plug-in class; ``__gtype__`` names the class, as GObject's does."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.__gtype__ = cls

    def set_help_domain(self, domain_name: str, domain_uri) -> None:
        # gimp_plug_in_set_help_domain: the help ids of this plug-in's procedures are
        # looked up in DOMAIN_URI/LOCALE/gimp-help.xml.
        HELP_DOMAINS[domain_name] = domain_uri.get_path()


#: Help domain name -> folder, as plug-ins registered them.
HELP_DOMAINS: dict[str, str] = {}


class PDB:
    def __init__(self):
        self.procedures: dict[str, ImageProcedure] = {}

    def lookup_procedure(self, name: str) -> ImageProcedure | None:
        return self.procedures.get(name)


_PDB = PDB()


def get_pdb() -> PDB:
    return _PDB


def main(gtype: type, argv: list[str]) -> int:
    """Register the plug-in's procedures in the PDB, as GIMP does when it queries it."""
    plugin = gtype()
    plugin.do_set_i18n(plugin.__class__.__name__)
    for name in plugin.do_query_procedures():
        _PDB.procedures[name] = plugin.do_create_procedure(name)
    return 0


def mock_reset() -> None:
    """Forget every image, procedure and progress call (between tests)."""
    _IMAGES.clear()
    _FILES.clear()
    _PDB.procedures.clear()
    PROGRESS.clear()
    sys.modules.pop("patina_gimp_plugin", None)


# --------------------------------------------------------------------------
# Files: an XCF keeps the whole image (layers, paths, selection, parasites)

_FILES: dict[str, Image] = {}


def file_save(run_mode: RunMode, image: Image, file, options) -> bool:
    saved = image.duplicate()
    _IMAGES.remove(saved)
    saved._paths = list(image._paths)
    _FILES[file.get_path()] = saved
    return True


def file_load(run_mode: RunMode, file) -> Image:
    loaded = _FILES[file.get_path()].duplicate()
    loaded._paths = list(_FILES[file.get_path()]._paths)
    return loaded
