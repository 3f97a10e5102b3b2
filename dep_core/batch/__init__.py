"""``dep batch``: descriptors for whole datasets on Dask distributed (docs/SPEC.md §10).

Above ``core`` and ``io`` (it computes and writes what ``dep compute`` does) and below the
evaluation and the command line, which run their own work on the same engine:

* :mod:`~dep_core.batch.engine` starts a local cluster of worker processes (sized by the cores
  and the memory budget) or connects to a running scheduler;
* :mod:`~dep_core.batch.inputs` expands files, folders and glob patterns into mesh files;
* :mod:`~dep_core.batch.tasks` is what a worker runs for one mesh: every requested descriptor,
  the DEP family sharing one geodesic matrix; it receives the file's bytes, never its path;
* :mod:`~dep_core.batch.run` submits the tasks, writes each output atomically as its task
  finishes, keeps ``manifest.csv`` and skips what an earlier run already made.
"""
