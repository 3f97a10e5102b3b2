"""``dep evaluate``: the paper's matching evaluation (docs/SPEC.md §8) and its map figures.

The top library layer: it may import every package below it and only the command line imports
it (it is not part of ``dep_core``'s public API).
"""
