"""Skeleton representation of a garment lying flat (section III-A of the paper).

An RGB image is background-masked, binarized, thinned with Lee's algorithm and turned into a
graph whose nodes are the candidate pick and place points. ``skeleton`` is the base package of
foldtree: the root exception and the garment classes live here because every other package
depends on them.
"""

from skeleton.kernel_cache import configure_numba_cache

# Before any module of the package defines a numba kernel (see skeleton.kernel_cache).
configure_numba_cache()
