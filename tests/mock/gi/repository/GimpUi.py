"""GimpUi: dialogs without a screen. ``ANSWER`` is what the next dialog's ``run`` returns."""

ANSWER = True
SHOWN: list[str] = []  # titles of the dialogs run, for tests
BOUND: list[tuple] = []  # (title, argument, sensitive, boolean argument, reverse) bound


def init(name: str) -> None:
    pass


class ProcedureDialog:
    def __init__(self, procedure, config, title: str):
        self.procedure, self.config, self.title = procedure, config, title

    @classmethod
    def new(cls, procedure, config, title: str) -> "ProcedureDialog":
        return cls(procedure, config, title)

    def fill(self, properties) -> None:
        pass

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
        return ANSWER

    def destroy(self) -> None:
        pass
