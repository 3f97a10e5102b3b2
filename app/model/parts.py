"""Version counters for the parts of the viewer's state, and values memoised on them.

Each part of :class:`~app.model.ViewerModel`'s state that a derived value reads (a mesh, the
values of one descriptor of one slot, the pick, the ground truth, the map, the parameters)
carries a version: the setter that changes the part bumps it, including a column written into
a running computation's array *in place*. A derived value (a colour range, the normalised
descriptors, a dissimilarity map, the map's error) is memoised with the versions it read as its
key, so it is recomputed exactly when one of them moved: nothing is cleared by hand and nothing
is keyed by ``id()`` (an array written in place keeps its id; a freed one's id is reused).

Versions come from one counter of the model, so a part dropped and set again never gets back an
old version.
"""
from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any


class Versions:
    """The version of every part of a state; a part never bumped is at version 0.

    Examples
    --------
    >>> v = Versions()
    >>> v.of("pick"), v.bump("pick"), v.of("pick"), v.bump("pick", ("mesh", "A"))
    (0, 1, 1, 2)
    >>> v.of(("mesh", "A"), "pick")
    (2, 2)
    """

    def __init__(self) -> None:
        self._clock = 0
        self._at: dict[Hashable, int] = {}

    def bump(self, *parts: Hashable) -> int:
        """Mark ``parts`` changed (one tick for all); returns the new version."""
        self._clock += 1
        for part in parts:
            self._at[part] = self._clock
        return self._clock

    def of(self, *parts: Hashable):
        """The version of one part, or a tuple of the versions of several."""
        if len(parts) == 1:
            return self._at.get(parts[0], 0)
        return tuple(self._at.get(p, 0) for p in parts)


class Memo:
    """Derived values, each kept under a name for the latest key (of versions) only.

    Examples
    --------
    >>> calls = []
    >>> memo = Memo()
    >>> f = lambda: calls.append(1) or len(calls)
    >>> memo.get("x", (1,), f), memo.get("x", (1,), f), memo.get("x", (2,), f)
    (1, 1, 2)
    """

    def __init__(self) -> None:
        self._store: dict[Hashable, tuple[Hashable, Any]] = {}

    def get(self, name: Hashable, key: Hashable, compute: Callable[[], Any]) -> Any:
        hit = self._store.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        value = compute()
        self._store[name] = (key, value)
        return value

    def put(self, name: Hashable, key: Hashable, value: Any) -> None:
        """A value computed elsewhere (a job) for ``key``."""
        self._store[name] = (key, value)


__all__ = ["Memo", "Versions"]
