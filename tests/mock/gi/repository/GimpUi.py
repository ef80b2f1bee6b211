"""GimpUi: dialogs without a screen. ``ANSWER`` is what the next dialog's ``run`` returns."""

from . import Gtk

ANSWER = True
SHOWN: list[str] = []  # titles of the dialogs run, for tests
DIALOGS: list = []  # every dialog made, for tests
USER = None  # what the user does in a dialog before its answer: called with the dialog
BOUND: list[tuple] = []  # (title, argument, sensitive, boolean argument, reverse) bound


def init(name: str) -> None:
    pass


class ProcedureDialog:
    def __init__(self, procedure, config, title: str):
        self.procedure, self.config, self.title = procedure, config, title
        self.filled: list[str] = []  # the arguments fill() made widgets for, in order
        self._content = Gtk.Box()
        DIALOGS.append(self)

    @classmethod
    def new(cls, procedure, config, title: str) -> "ProcedureDialog":
        return cls(procedure, config, title)

    def fill(self, properties) -> None:
        # GIMP 3.0 has widgets for these argument types, not for paths (it warns and skips
        # them: here an error, so that the plug-in asks for none).
        names = list(self.procedure.arguments) if properties is None else list(properties)
        for name in names:
            if self.procedure.arguments[name][0] == "path":
                raise TypeError(f"gimp_procedure_dialog_get_widget: parameter {name} has non "
                                "supported type GParamObject for value type GimpPath")
        self.filled = names

    def get_content_area(self) -> Gtk.Box:
        return self._content

    def set_sensitive(self, prop: str, sensitive: bool, config, config_prop: str,
                      reverse: bool) -> None:
        # GIMP 3.0's gimp_procedure_dialog_set_sensitive: the widget of ``prop`` follows
        # the boolean ``config_prop`` of ``config`` (inverted when ``reverse``).
        arguments = config.procedure.arguments
        if prop not in arguments or arguments.get(config_prop, ("",))[0] != "boolean":
            raise TypeError(f"set_sensitive: no argument {prop!r} or no boolean {config_prop!r}")
        BOUND.append((self.title, prop, sensitive, config_prop, reverse))

    def run(self) -> bool:
        SHOWN.append(self.title)
        if USER is not None:
            USER(self)
        return ANSWER

    def destroy(self) -> None:
        pass
