"""dep_core — the DEP (Discrete Time Evolution Process) shape descriptor.

A small, pure library: numpy arrays in, numpy arrays out, no GUI. The public API::

    mesh = dep_core.load_mesh("a.off")                       # MeshError names file + problem
    dist = dep_core.geodesic_distances(mesh)                 # (N, N) float32
    desc = dep_core.dep_descriptor(dist, mesh.areas)         # (N, 16): the paper's DEP16
    res = dep_core.compute_descriptor(mesh, dep_core.DescriptorSpec(kind="dep"))
    heat = dep_core.dissimilarity(desc_a[i], desc_b)         # (N_b,)
    pairs = dep_core.nearest_neighbours(desc_a, desc_b)

The layers, bottom to top (each imports only the ones below it; docs/ARCHITECTURE.md):
``core`` (numerics) → ``io`` (files, cache) → ``correspondence`` (ground truth, functional
maps) → ``evaluation`` (``dep evaluate``) → ``cli``. The public names are listed once, in
``__init__.pyi``, and imported lazily so that ``import dep_core`` stays cheap (the CLI starts
fast).
"""
import lazy_loader as _lazy

from ._version import __version__  # noqa: F401 (a public attribute)

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
