"""DEP Viewer: the two-mesh desktop viewer (PySide6 + pyvistaqt).

Qt lives only here; the computations are :mod:`dep_core`'s public API. Start it with
``python main.py [A B]`` or the ``dep-viewer`` console script (:func:`app.launcher.main`).
"""
