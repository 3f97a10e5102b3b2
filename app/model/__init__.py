"""The viewer's model, without Qt: importable and testable with no display (tests/test_model.py).

* :mod:`~app.model.params`: the slots, descriptor kinds, colour maps and :class:`Parameters`;
* :mod:`~app.model.viewer`: :class:`ViewerModel`, the state of one window, and the psygnal
  events it emits (:class:`ViewerEvents`); everything derived from the state;
* :mod:`~app.model.camera`: the up axis, framing, occlusion and turning of the views;
* :mod:`~app.model.colour`: the colour range (percentile clip, manual, log, lock);
* :mod:`~app.model.map_state`: the correspondence as the views show it (:class:`MapInputs`,
  :class:`MapResult`, the checkerboard pattern and its pull-back);
* :mod:`~app.model.jobs`: the computations as :class:`Job` objects for the worker
  (:mod:`app.worker`; the map's basis as a background follow-up, :func:`basis_job`), their
  estimates and the one error ladder (:func:`failure_message`).

Only ``dep_core``'s public names are used (tests/test_architecture.py).
"""
from . import camera
from .colour import ColourSettings, colour_range, tick_format
from .jobs import (
                   Job,
                   basis_job,
                   correspondence_job,
                   descriptor_job,
                   estimate,
                   failure_message,
                   format_bytes,
                   format_seconds,
                   proxy_size,
)
from .map_state import CELLS, MapInputs, MapResult, pattern, pull_back
from .params import (
                   COLORMAPS,
                   KIND_LABELS,
                   KINDS,
                   NORMALIZATIONS,
                   SCALE_SYMBOLS,
                   SLOTS,
                   Parameters,
                   normalization_for,
                   other,
)
from .viewer import Shown, ViewerEvents, ViewerModel, finite_range

__all__ = [
                   "CELLS",
                   "COLORMAPS",
                   "KINDS",
                   "KIND_LABELS",
                   "NORMALIZATIONS",
                   "SCALE_SYMBOLS",
                   "SLOTS",
                   "ColourSettings",
                   "Job",
                   "MapInputs",
                   "MapResult",
                   "Parameters",
                   "Shown",
                   "ViewerEvents",
                   "ViewerModel",
                   "basis_job",
                   "camera",
                   "colour_range",
                   "correspondence_job",
                   "descriptor_job",
                   "estimate",
                   "failure_message",
                   "finite_range",
                   "format_bytes",
                   "format_seconds",
                   "normalization_for",
                   "other",
                   "pattern",
                   "proxy_size",
                   "pull_back",
                   "tick_format",
]
