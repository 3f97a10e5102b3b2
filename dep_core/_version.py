"""The package version (one place; read by the provenance JSON, the cache key and ``--version``)."""

__version__ = "0.1.0"
