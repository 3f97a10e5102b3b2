"""``dep evaluate``: the paper's matching evaluation (docs/SPEC.md §8) and its map figures.

The top library layer: it may import every package below it and only the command line imports
it, through :mod:`.command` (it is not part of ``dep_core``'s public API). Inside, imports go one
way, bottom to top:

``protocol``   the constants and variants of docs/SPEC.md §8 (seeds, counts, τ grid, variants)
``timing``     wall time per stage, the progress-log type
``datasets``   dataset layouts and readers, pairs, ground truth, the order shapes are visited
``metrics``    the AUC sample, AUC from wins, ROC, geodesic-error curves, pooled statistics
``shapes``     the raw descriptors of one shape, computed once from shared geodesics
``descriptors``  the descriptor evaluation (Table 2, Figs. 7, 8, 21): ``dep evaluate``
``maps``       the functional-map evaluation (Figs. 9, 11, our pipeline): ``--maps``
``report``     markdown, JSON and PNG outputs of both
``command``    argparse ``add_parser`` and ``run``: the data folder, the runs
"""
