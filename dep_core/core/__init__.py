"""The numerical core: meshes, geodesics, DEP, HKS/WKS, descriptors, matching, proxies.

The bottom layer of ``dep_core``: it imports nothing from the packages above it (``io``,
``correspondence``, ``evaluation``, the CLI). Everything here takes and returns numpy arrays and
:class:`~dep_core.core.mesh.Mesh` objects; reading and writing files is :mod:`dep_core.io`'s job
(the descriptor cache enters :func:`~dep_core.core.descriptors.compute_descriptor` as an object
passed in, never imported).
"""
