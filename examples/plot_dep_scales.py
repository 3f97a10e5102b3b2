"""
DEP at three scales
===================

The DEP score of every vertex of the demo figure at a small, a middle and a large scale δ.
"""
import dep_core

print(dep_core.PAPER_SCALES)
