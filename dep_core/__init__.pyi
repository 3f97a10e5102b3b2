# The public API of dep_core: the one table. ``dep_core/__init__.py`` loads these names lazily
# from it (lazy_loader.attach_stub), type checkers and IDEs read it as the package's stub, and
# tests/test_architecture.py checks that every name resolves. Add a public name here and nowhere
# else (``X as X`` marks a name re-exported for type checkers).
from ._version import __version__ as __version__

# DEP and its ablations
from .core.dep import DEFAULT_C as DEFAULT_C
from .core.dep import PAPER_SCALES as PAPER_SCALES
from .core.dep import agd as agd
from .core.dep import chosen_scales as chosen_scales
from .core.dep import dep_descriptor as dep_descriptor
from .core.dep import dep_from_relation as dep_from_relation
from .core.dep import dep_reference as dep_reference
from .core.dep import finite_diameter as finite_diameter
from .core.dep import one_step as one_step
from .core.dep import raw_d as raw_d
from .core.dep import score_operator as score_operator
from .core.dep import uniform_scales as uniform_scales

# the one entry point for descriptors
from .core.descriptors import DescriptorResult as DescriptorResult
from .core.descriptors import DescriptorSpec as DescriptorSpec
from .core.descriptors import compute_descriptor as compute_descriptor
from .core.descriptors import estimate_seconds as estimate_seconds
from .core.descriptors import warm_up as warm_up
from .core.diameter import exact_diameter as exact_diameter

# errors
from .core.errors import Cancelled as Cancelled
from .core.errors import DepError as DepError
from .core.errors import MemoryBudgetError as MemoryBudgetError
from .core.errors import MeshError as MeshError
from .core.errors import ParameterError as ParameterError

# geodesics and the memory budget
from .core.geodesics import check_budget as check_budget
from .core.geodesics import estimate_bytes as estimate_bytes
from .core.geodesics import format_size as format_size
from .core.geodesics import geodesic_distances as geodesic_distances
from .core.geodesics import memory_budget as memory_budget

# matching in descriptor space
from .core.matching import default_normalization as default_normalization
from .core.matching import dissimilarity as dissimilarity
from .core.matching import nearest_neighbours as nearest_neighbours
from .core.matching import normalize_descriptors as normalize_descriptors

# meshes
from .core.mesh import Mesh as Mesh
from .core.mesh import icosphere as icosphere
from .core.mesh import mesh_from_arrays as mesh_from_arrays
from .core.paths import PathPlan as PathPlan
from .core.paths import plan_path as plan_path
from .core.progress import CancelCheck as CancelCheck
from .core.progress import ProgressCallback as ProgressCallback

# large meshes
from .core.proxy import Proxy as Proxy
from .core.proxy import build_proxy as build_proxy
from .core.proxy import choose_proxy as choose_proxy

# spectral baselines
from .core.spectral import descriptor_distances as descriptor_distances
from .core.spectral import diffusion_distances as diffusion_distances
from .core.spectral import eigenpairs as eigenpairs
from .core.spectral import hks as hks
from .core.spectral import hks_relation as hks_relation
from .core.spectral import laplacian as laplacian
from .core.spectral import wks as wks

# correspondence: ground truth
from .correspondence.ground_truth import correspondence_lookup as correspondence_lookup
from .correspondence.ground_truth import geodesic_error as geodesic_error
from .correspondence.ground_truth import is_map_flipped as is_map_flipped
from .correspondence.ground_truth import load_correspondence as load_correspondence
from .correspondence.ground_truth import symmetric_truth_path as symmetric_truth_path

# correspondence: the one entry point, its options and result
from .correspondence.options import CorrespondenceOptions as CorrespondenceOptions
from .correspondence.pipeline import Correspondence as Correspondence
from .correspondence.pipeline import choose_operator as choose_operator
from .correspondence.pipeline import compute_correspondence as compute_correspondence
from .correspondence.pipeline import correspondence_basis as correspondence_basis
from .correspondence.pipeline import fits_exact_path as fits_exact_path

# files: exports and the cache
from .io.atomic import ExportError as ExportError
from .io.atomic import atomic_write as atomic_write
from .io.cache import CacheWarning as CacheWarning
from .io.cache import DescriptorCache as DescriptorCache
from .io.cache import default_cache as default_cache
from .io.export import export_descriptors as export_descriptors
from .io.export import export_matches as export_matches
from .io.export import export_scalar_map as export_scalar_map
from .io.export import read_descriptor_file as read_descriptor_file
from .io.formats import SUPPORTED_FORMATS as SUPPORTED_FORMATS
from .io.meshes import load_mesh as load_mesh
from .io.meshes import parse_mesh as parse_mesh
