"""The mesh formats :func:`dep_core.load_mesh` reads, and their extensions (docs/SPEC.md §4).

A leaf module (no imports): the command line's ``--help`` and the viewer's file dialog list the
extensions from here without loading any reader.
"""

#: Formats :func:`dep_core.load_mesh` reads, and the extensions that go with them. The format is
#: detected from the content; the extension is only a hint.
SUPPORTED_FORMATS = {
    "off": (".off",),
    "obj": (".obj",),
    "ply": (".ply",),
    "stl": (".stl",),
    "medit": (".mesh",),
    "gltf": (".gltf", ".glb"),
    "vtk": (".vtk",),
    "vtu": (".vtu",),
    "vtp": (".vtp",),
    "gmsh": (".msh",),
}

#: A name for people, per format.
FORMAT_NAMES = {
    "off": "OFF", "obj": "Wavefront OBJ", "ply": "PLY", "stl": "STL", "medit": "Medit",
    "gltf": "glTF 2.0", "vtk": "legacy VTK", "vtu": "VTK XML UnstructuredGrid",
    "vtp": "VTK XML PolyData", "gmsh": "Gmsh",
}


#: The short name messages use, per format.
SHORT_NAMES = {
    "off": "OFF", "obj": "OBJ", "ply": "PLY", "stl": "STL", "medit": "Medit", "gltf": "glTF",
    "vtk": "VTK", "vtu": "VTU", "vtp": "VTP", "gmsh": "Gmsh",
}


def extensions() -> list[str]:
    """Every supported extension, in the order of :data:`SUPPORTED_FORMATS`.

    >>> extensions()[:3]
    ['.off', '.obj', '.ply']
    """
    return [e for exts in SUPPORTED_FORMATS.values() for e in exts]


def describe() -> str:
    """One line for help texts: ``OFF (.off), Wavefront OBJ (.obj), ...``."""
    return ", ".join(f"{FORMAT_NAMES[f]} ({' '.join(exts)})" for f, exts in SUPPORTED_FORMATS.items())
