"""Progress reporting and cancellation shared by every long computation.

Long functions take ``progress(fraction, stage)`` (fraction in [0, 1] of *that* function's work)
and ``cancel()`` (returns True to stop). :class:`Reporter` maps a sub-task onto a slice of the
parent's range so nested stages report one monotone fraction.
"""
from __future__ import annotations

from collections.abc import Callable

from .errors import Cancelled

#: ``progress(fraction, stage)``: a fraction in [0, 1] of the call's work and a stage name.
ProgressCallback = Callable[[float, str], None]
#: ``cancel()``: returns True to stop the computation (it raises :class:`dep_core.Cancelled`).
CancelCheck = Callable[[], bool]


class Reporter:
    """Forward progress of a sub-task into the slice ``[start, stop]`` of a parent callback."""

    def __init__(
        self,
        progress: ProgressCallback | None = None,
        cancel: CancelCheck | None = None,
        start: float = 0.0,
        stop: float = 1.0,
    ):
        self._progress = progress
        self._cancel = cancel
        self.start = start
        self.stop = stop

    def __call__(self, fraction: float, stage: str) -> None:
        self.check()
        if self._progress is not None:
            f = min(max(fraction, 0.0), 1.0)
            self._progress(self.start + (self.stop - self.start) * f, stage)

    def check(self) -> None:
        """Raise :class:`Cancelled` if the cancel check says so."""
        if self._cancel is not None and self._cancel():
            raise Cancelled()

    def sub(self, start: float, stop: float) -> Reporter:
        """A reporter for the part ``[start, stop]`` (fractions of this reporter's range)."""
        span = self.stop - self.start
        return Reporter(self._progress, self._cancel,
                        self.start + span * start, self.start + span * stop)
