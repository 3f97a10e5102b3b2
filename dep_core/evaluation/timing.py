"""The bookkeeping of a run: wall time per stage, and the type of the progress log."""
from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: A progress logger: one line of text per call (``dep evaluate`` prints them on stderr).
Log = Callable[[str], None]


def quiet(msg: str) -> None:
    """The logger that says nothing."""


class Timer:
    """Wall time per stage, summed.

    Examples
    --------
    >>> t = Timer()
    >>> t.add("load", 1.5); t.add("load", 0.5)
    >>> with t("sort"):
    ...     pass
    >>> t.seconds["load"], t.counts["load"], sorted(t.seconds)
    (2.0, 2, ['load', 'sort'])
    """

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)

    def add(self, stage: str, seconds: float, count: int = 1) -> None:
        self.seconds[stage] += seconds
        self.counts[stage] += count

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.add(stage, time.perf_counter() - t0)
