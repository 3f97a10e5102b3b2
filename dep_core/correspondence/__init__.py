"""Correspondences between two shapes: ground truth, functional maps, one entry point.

Layer three of ``dep_core``: imports :mod:`dep_core.core` and :mod:`dep_core.io` only.
:func:`~dep_core.correspondence.pipeline.compute_correspondence` is the one function the
command line and the viewer call; the choice of commutativity operator is made there.
"""
