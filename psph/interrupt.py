"""SIGINT and SIGTERM as a request to stop at the end of the current step.

Ctrl-C, or a scheduler's SIGTERM at the time limit, must not throw away a run: the handler only notes the
signal, and the step loop (on every rank, through one collective test per step) stops cleanly, writes a
checkpoint and says how to go on. A second Ctrl-C stops at once (KeyboardInterrupt), for a user who will
not wait for the step to end.
"""

from __future__ import annotations

import signal

EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}   # 128 + signal number, as a shell reports it


class StopRequest:
    """Installed once per process; `signal` is the first signal received (None until then)."""

    def __init__(self, on_signal=None):
        self.signal: int | None = None
        self._previous = {}
        self._on_signal = on_signal   # called with the signal's name when the first one arrives

    def install(self) -> "StopRequest":
        for sig in EXIT_STATUS:
            try:
                self._previous[sig] = signal.signal(sig, self._note)
            except ValueError:   # not the main thread (e.g. a test runner's worker): signals stay as they were
                pass
        return self

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _note(self, signum, frame):
        if self.signal is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt   # the second Ctrl-C: the user will not wait
        first = self.signal is None
        self.signal = signum
        if first and self._on_signal is not None:
            self._on_signal(self.name)

    def adopt(self, signum: int) -> None:
        """Take a signal another rank received as this rank's own."""
        if self.signal is None:
            self.signal = signum

    @property
    def requested(self) -> bool:
        return self.signal is not None

    @property
    def name(self) -> str:
        return signal.Signals(self.signal).name if self.signal is not None else ""

    @property
    def exit_status(self) -> int:
        return EXIT_STATUS.get(self.signal, 1)
