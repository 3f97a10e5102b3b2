"""The command-line arguments of the Dask engine, shared by ``dep batch`` and ``dep evaluate``.

Argparse only (no Dask, no numerics), so building the parser stays cheap: the commands import
:mod:`~dep_core.batch.engine` when they run.
"""
from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1.

    Examples
    --------
    >>> positive_int("3")
    3
    >>> positive_int("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a positive integer, got '0'
    """
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def nonnegative_int(text: str) -> int:
    """An argparse type: an integer >= 0.

    Examples
    --------
    >>> nonnegative_int("0")
    0
    >>> nonnegative_int("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected an integer >= 0, got '-1'
    """
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return v


def add_engine_options(parser: argparse.ArgumentParser, work: str, without: str) -> None:
    """``--workers N`` / ``--scheduler ADDRESS`` (exclusive): where ``work`` runs.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    work : str
        What runs on the engine, for the help text ("the tasks").
    without : str
        What happens when neither is given, for the help text.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_engine_options(p, "the tasks", "as many workers as fit")
    >>> p.parse_args(["--workers", "2"])
    Namespace(workers=2, scheduler=None)
    """
    eng = parser.add_mutually_exclusive_group()
    eng.add_argument("--workers", type=positive_int, metavar="N",
                     help=f"run {work} on a local Dask cluster of N worker processes "
                     f"(default: {without})")
    eng.add_argument("--scheduler", metavar="ADDRESS",
                     help=f"run {work} on a running Dask scheduler, e.g. tcp://host:8786 "
                     "(its workers need the project installed, not the files; docs/BATCH.md)")
