# The public API of dep_core: the one table. ``dep_core/__init__.py`` loads these names lazily
# from it (lazy_loader.attach_stub), type checkers and IDEs read it as the package's stub, and
# tests/test_architecture.py checks that every name resolves. Add a public name here and nowhere
# else (``X as X`` marks a name re-exported for type checkers).
from ._version import __version__ as __version__

# errors
from .core.errors import (
    Cancelled as Cancelled,
    DepError as DepError,
    MemoryBudgetError as MemoryBudgetError,
    MeshError as MeshError,
    ParameterError as ParameterError,
)
from .core.progress import (
    CancelCheck as CancelCheck,
    ProgressCallback as ProgressCallback,
)

# meshes
from .core.mesh import (
    Mesh as Mesh,
    icosphere as icosphere,
    mesh_from_arrays as mesh_from_arrays,
)
from .io.formats import SUPPORTED_FORMATS as SUPPORTED_FORMATS
from .io.meshes import (
    load_mesh as load_mesh,
    parse_mesh as parse_mesh,
)

# geodesics and the memory budget
from .core.geodesics import (
    check_budget as check_budget,
    estimate_bytes as estimate_bytes,
    format_size as format_size,
    geodesic_distances as geodesic_distances,
    memory_budget as memory_budget,
)

# DEP and its ablations
from .core.dep import (
    DEFAULT_C as DEFAULT_C,
    PAPER_SCALES as PAPER_SCALES,
    agd as agd,
    dep_descriptor as dep_descriptor,
    dep_from_relation as dep_from_relation,
    dep_reference as dep_reference,
    finite_diameter as finite_diameter,
    one_step as one_step,
    raw_d as raw_d,
    score_operator as score_operator,
    uniform_scales as uniform_scales,
)

# the one entry point for descriptors
from .core.descriptors import (
    DescriptorResult as DescriptorResult,
    DescriptorSpec as DescriptorSpec,
    compute_descriptor as compute_descriptor,
    estimate_seconds as estimate_seconds,
    warm_up as warm_up,
)

# large meshes
from .core.proxy import (
    Proxy as Proxy,
    build_proxy as build_proxy,
    choose_proxy as choose_proxy,
)

# spectral baselines
from .core.spectral import (
    descriptor_distances as descriptor_distances,
    diffusion_distances as diffusion_distances,
    eigenpairs as eigenpairs,
    hks as hks,
    hks_relation as hks_relation,
    laplacian as laplacian,
    wks as wks,
)

# matching in descriptor space
from .core.matching import (
    default_normalization as default_normalization,
    dissimilarity as dissimilarity,
    nearest_neighbours as nearest_neighbours,
    normalize_descriptors as normalize_descriptors,
)

# files: exports and the cache
from .io.atomic import (
    ExportError as ExportError,
    atomic_write as atomic_write,
)
from .io.export import (
    export_descriptors as export_descriptors,
    export_matches as export_matches,
    export_scalar_map as export_scalar_map,
    read_descriptor_file as read_descriptor_file,
)
from .io.cache import (
    CacheWarning as CacheWarning,
    DescriptorCache as DescriptorCache,
    default_cache as default_cache,
)

# correspondence: ground truth
from .correspondence.ground_truth import (
    correspondence_lookup as correspondence_lookup,
    geodesic_error as geodesic_error,
    load_correspondence as load_correspondence,
)

# correspondence: the one entry point, its options and result
from .correspondence.options import CorrespondenceOptions as CorrespondenceOptions
from .correspondence.pipeline import (
    Correspondence as Correspondence,
    choose_operator as choose_operator,
    compute_correspondence as compute_correspondence,
    fits_exact_path as fits_exact_path,
)
