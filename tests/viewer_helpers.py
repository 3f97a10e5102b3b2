"""What the viewer tests (tests/test_app*.py) share: how long to wait, and loading a pair."""
from __future__ import annotations

WAIT = 60_000  # ms: generous, the machine is shared


def wait_idle(qtbot, win, timeout=WAIT):
    """Until the window's descriptor queue has nothing running or queued."""
    qtbot.waitUntil(lambda: not win.queue.busy, timeout=timeout)


def load_pair(qtbot, win, files):
    """Open ``files`` as A and B and wait until their descriptors are computed."""
    assert win.open_mesh("A", files[0])
    assert win.open_mesh("B", files[1])
    wait_idle(qtbot, win)
