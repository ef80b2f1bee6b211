"""GLib: errors, byte buffers and timeouts (run by the test with :func:`run_pending`, as
GTK's main loop would while a dialog is open)."""


class Error(Exception):
    """``GLib.Error(message)``; ``message`` is empty for a plain success value."""

    def __init__(self, message: str = ""):
        super().__init__(message)
        self.message = message


class Bytes:
    def __init__(self, data: bytes):
        self._data = bytes(data)

    @classmethod
    def new(cls, data) -> "Bytes":
        return cls(data)

    def get_data(self) -> bytes:
        return self._data

    def get_size(self) -> int:
        return len(self._data)


_TIMEOUTS: dict[int, tuple] = {}  # source id -> (function, args, interval in ms)


def timeout_add(interval: int, function, *args) -> int:
    source = 1 + max(_TIMEOUTS, default=0)
    _TIMEOUTS[source] = (function, args, interval)
    return source


def source_remove(source: int) -> bool:
    return _TIMEOUTS.pop(source, None) is not None


def run_pending(longest: int | None = None) -> int:
    """Run the timeouts added so far, as their intervals passed (only those of at most
    ``longest`` ms: that much time passed); returns how many ran."""
    ran = 0
    for source in sorted(_TIMEOUTS):
        entry = _TIMEOUTS.get(source)
        if entry is None or (longest is not None and entry[2] > longest):
            continue
        del _TIMEOUTS[source]
        if entry[0](*entry[1]):  # True: again, at the next interval
            _TIMEOUTS[source] = entry
        ran += 1
    return ran
