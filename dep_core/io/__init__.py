"""Files: mesh readers (one module per format, chosen by content), exports, the cache.

Layer two of ``dep_core``: imports only :mod:`dep_core.core`. Every file it writes goes through
:mod:`dep_core.io.atomic` (a temporary file in the same folder, then one rename).
"""
