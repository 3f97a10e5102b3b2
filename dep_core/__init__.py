"""dep_core — the DEP (Discrete Time Evolution Process) shape descriptor.

A small, pure library: numpy arrays in, numpy arrays out, no GUI. The public API::

    mesh = dep_core.load_mesh("a.off")                       # MeshError names file + problem
    dist = dep_core.geodesic_distances(mesh)                 # (N, N) float32
    desc = dep_core.dep_descriptor(dist, mesh.areas)         # (N, 16): the paper's DEP16
    res = dep_core.compute_descriptor(mesh, dep_core.DescriptorSpec(kind="dep"))
    heat = dep_core.dissimilarity(desc_a[i], desc_b)         # (N_b,)
    pairs = dep_core.nearest_neighbours(desc_a, desc_b)

Names are imported lazily so that ``import dep_core`` stays cheap (the CLI starts fast).
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

_EXPORTS = {
    # errors
    "DepError": "errors", "MeshError": "errors", "ParameterError": "errors",
    "MemoryBudgetError": "errors", "Cancelled": "errors",
    # meshes
    "Mesh": "mesh", "mesh_from_arrays": "mesh",
    "load_mesh": "mesh_io",
    # geodesics
    "geodesic_distances": "geodesics", "memory_budget": "geodesics",
    "check_budget": "geodesics", "estimate_bytes": "geodesics", "format_size": "geodesics",
    # DEP
    "PAPER_SCALES": "dep", "DEFAULT_C": "dep", "uniform_scales": "dep",
    "dep_descriptor": "dep", "dep_reference": "dep", "one_step": "dep", "agd": "dep",
    "raw_d": "dep", "score_operator": "dep", "dep_from_relation": "dep",
    "finite_diameter": "dep",
    # one entry point
    "DescriptorSpec": "descriptors", "DescriptorResult": "descriptors",
    "compute_descriptor": "descriptors", "estimate_seconds": "descriptors",
    "warm_up": "descriptors", "icosphere": "mesh",
    # spectral
    "laplacian": "spectral", "eigenpairs": "spectral", "hks": "spectral", "wks": "spectral",
    "diffusion_distances": "spectral", "hks_relation": "spectral",
    "descriptor_distances": "spectral",
    # matching
    "dissimilarity": "matching", "nearest_neighbours": "matching",
    "normalize_descriptors": "matching", "default_normalization": "matching",
    # export / cache
    "export_descriptors": "export", "export_matches": "export",
    "export_scalar_map": "export", "read_descriptor_file": "export", "ExportError": "export",
    "DescriptorCache": "cache", "default_cache": "cache", "CacheWarning": "cache",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dep_core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__


if TYPE_CHECKING:  # for type checkers and IDEs
    from .cache import CacheWarning, DescriptorCache, default_cache  # noqa: F401
    from .dep import (DEFAULT_C, PAPER_SCALES, agd, dep_descriptor, dep_from_relation,  # noqa
                      dep_reference, finite_diameter, one_step, raw_d, score_operator,
                      uniform_scales)
    from .descriptors import DescriptorResult, DescriptorSpec, compute_descriptor  # noqa
    from .export import (ExportError, export_descriptors, export_matches,  # noqa
                         export_scalar_map, read_descriptor_file)
    from .errors import Cancelled, DepError, MemoryBudgetError, MeshError, ParameterError  # noqa
    from .geodesics import check_budget, estimate_bytes, geodesic_distances, memory_budget  # noqa
    from .matching import (default_normalization, dissimilarity, nearest_neighbours,  # noqa
                           normalize_descriptors)
    from .mesh import Mesh, mesh_from_arrays  # noqa
    from .mesh_io import load_mesh  # noqa
    from .spectral import (descriptor_distances, diffusion_distances, eigenpairs, hks,  # noqa
                           hks_relation, laplacian, wks)
