"""Exceptions raised by :mod:`dep_core`.

Every error that bad input can cause derives from :class:`DepError`, so a caller (the CLI, the
viewer) can catch one type, show ``str(err)`` to the user and never a traceback.
"""
from __future__ import annotations


class DepError(Exception):
    """Base class of every error caused by bad input or bad parameters."""


class MeshError(DepError):
    """A mesh file or mesh arrays that cannot be used.

    ``str(err)`` reads ``"<file>: <problem>"``.
    """

    def __init__(self, source: str | None, problem: str):
        self.source = source or "<arrays>"
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")


class ParameterError(DepError, ValueError):
    """A parameter outside its domain (a scale outside (0, 1], c outside (0, 1), ...)."""


class MemoryBudgetError(DepError):
    """The exact N x N path would need more memory than the budget allows."""


class Cancelled(Exception):
    """Raised inside a computation when its cancel check returns True.

    Not a :class:`DepError`: cancelling is not bad input.
    """
