# The public API of dep_core: the one table. ``dep_core/__init__.py`` loads these names lazily
# from it (lazy_loader.attach_stub), type checkers and IDEs read it as the package's stub, and
# tests/test_api.py checks that every name resolves. Add a public name here and nowhere else.
from ._version import __version__ as __version__

# errors
from .core.errors import Cancelled, DepError, MemoryBudgetError, MeshError, ParameterError
from .core.progress import CancelCheck, ProgressCallback

# meshes
from .core.mesh import Mesh, icosphere, mesh_from_arrays
from .io.meshes import SUPPORTED_FORMATS, load_mesh

# geodesics and the memory budget
from .core.geodesics import (check_budget, estimate_bytes, format_size, geodesic_distances,
                             memory_budget)

# DEP and its ablations
from .core.dep import (DEFAULT_C, PAPER_SCALES, agd, dep_descriptor, dep_from_relation,
                       dep_reference, finite_diameter, one_step, raw_d, score_operator,
                       uniform_scales)

# the one entry point for descriptors
from .core.descriptors import (DescriptorResult, DescriptorSpec, compute_descriptor,
                               estimate_seconds, warm_up)

# large meshes
from .core.proxy import Proxy, build_proxy, choose_proxy

# spectral baselines
from .core.spectral import (descriptor_distances, diffusion_distances, eigenpairs, hks,
                            hks_relation, laplacian, wks)

# matching in descriptor space
from .core.matching import (default_normalization, dissimilarity, nearest_neighbours,
                            normalize_descriptors)

# files: exports and the cache
from .io.atomic import ExportError, atomic_write
from .io.export import export_descriptors, export_matches, export_scalar_map, read_descriptor_file
from .io.cache import CacheWarning, DescriptorCache, default_cache

# correspondence: ground truth
from .correspondence.ground_truth import (correspondence_lookup, geodesic_error,
                                          load_correspondence)
