"""Compile (or load from the cache) the skeleton's numba kernels before they are needed.

Why: the pipeline's loops are numba kernels with ``cache=True``. On the first run of a fresh
checkout numba compiles them, which takes 35-45 s in all here; later runs load them from the
cache (``skeleton/__pycache__``, or a per-user directory: :mod:`skeleton.kernel_cache`) in well
under a second. Compiling lazily would put that minute inside the first skeleton extraction,
where it looks like a hang and trips deadlines (a behaviour tree's worker, a test's timeout, a
headset waiting for the skeleton). :func:`compile_kernels` pays it up front, where the caller
can say so.
"""

from __future__ import annotations

import logging
import time

import numpy as np

_log = logging.getLogger(__name__)


def compile_kernels() -> float:
    """Run every stage of the pipeline once per garment class (segmented, mask given, class
    inferred), so that the kernels these paths call are compiled or loaded; returns the time
    it took [s].

    Kernels only rare inputs reach (e.g. the wide closing of a fragmented print) still compile
    on first use, in a second or so each.
    """
    import cv2

    from skeleton.errors import FoldtreeError
    from skeleton.garment_classes import GarmentClass
    from skeleton.pipeline import extract_skeleton
    from skeleton.png_decode import decode_png_rgb
    from skeleton.synthetic import generate_garment

    started = time.perf_counter()
    _ok, tiny_png = cv2.imencode(".png", np.zeros((2, 2, 3), np.uint8))
    decode_png_rgb(tiny_png.tobytes())  # the image loader's kernel
    rng = np.random.default_rng(0)
    for cls in GarmentClass:
        gm = generate_garment(cls, rng)
        for kwargs in ({"garment_class": cls}, {"mask": gm.mask}):
            try:
                extract_skeleton(gm.image_rgb, **kwargs)
            except FoldtreeError as exc:  # the kernels it reached are compiled all the same
                _log.debug("warm-up garment %s: %s", cls.value, exc)
    elapsed = time.perf_counter() - started
    _log.debug("skeleton kernels ready in %.1f s", elapsed)
    return elapsed


__all__ = ["compile_kernels"]
