"""The package version (one place; read by the provenance JSON, the cache key and ``--version``)."""

#: The version of the package (PEP 440).
__version__ = "0.1.0"
