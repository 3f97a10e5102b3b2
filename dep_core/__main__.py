"""``python -m dep_core`` = the ``dep`` command line."""
from .cli import run

run()
