"""Call counters for tests: how often a library function ran during a journey."""
from __future__ import annotations


def count_calls(monkeypatch, calls: dict, module, name: str) -> None:
    """Replace ``module.name`` (for the test) by a wrapper that adds 1 to ``calls[name]`` per
    call and then calls the real function."""
    real = getattr(module, name)

    def spy(*a, **k):
        calls[name] = calls.get(name, 0) + 1
        return real(*a, **k)
    monkeypatch.setattr(module, name, spy)
