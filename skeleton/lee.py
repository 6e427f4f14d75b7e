"""Lee, Kashyap and Chu's thinning (1994) of a 2-D mask, compiled: scikit-image's result, faster.

Why a second implementation: scikit-image's ``skeletonize(method="lee")`` (the paper's thinning
and our reference) runs its 3-D code on a 2-D mask: every candidate pixel gathers a 3x3x3
neighbourhood, two planes of which are always empty, and checks it with an octree labelling and
an Euler table. On a mask of one plane all three of Lee's tests (not an end point, Euler
invariant, simple) depend only on the pixel's 8 in-plane neighbours, so they are evaluated here
once, at import, for all 256 neighbourhoods (:func:`deletable_table`, a literal port of the
reference's tests applied to a cube whose outer planes are empty), and the thinning loop
(:func:`thin_lee_compiled`) is the reference's loop with a table look-up in place of the tests,
compiled with numba. Everything else is kept exactly as scikit-image 0.26 runs a 2-D image:
the four in-plane border directions in its order (background above, below, right, left),
candidates collected in raster order, then re-checked sequentially in that order, where the
re-check asks only whether the pixel is still simple. The result is identical (tests compare it
with scikit-image on hand-made shapes, generated garments and random masks; a scikit-image
release that changes its loop would fail them) and several times faster on a garment at the
working resolution.

Neighbourhood bits: bit ``k`` of the index is the neighbour at ``(dr, dc) = _OFFSETS[k]``
(row, column offsets), 1 = foreground.
"""

from __future__ import annotations

import numba
import numpy as np

#: (row, column) offsets of the 8 neighbours; neighbour k is bit k of a table index.
_OFFSETS: tuple[tuple[int, int], ...] = (
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
)

# The reference's tables, from Lee et al. (1994) as scikit-image codes them
# (skimage/morphology/_skeletonize_lee_cy.pyx.in). Cube index of (plane, row, column) offsets
# (dp, dr, dc): 9 * (dp + 1) + 3 * (dc + 1) + (dr + 1) -- the reference's neighbourhood order.
_EULER_ODD = (
    1, -1, -1, 1, -3, -1, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1, -3, -1,
    3, 1, 1, -1, 3, 1, -1, 1, 1, -1, 3, 1, 1, -1, -3, 3, -1, 1, 1,
    3, -1, 1, -1, 1, 1, -1, 3, 1, 1, -1, 1, 3, 3, 1, 5, 3, 3, 1,
    -1, 1, 1, -1, 3, 1, 1, -1, -7, -1, -1, 1, -3, -1, -1, 1, -1,
    1, 1, -1, 3, 1, 1, -1, -3, -1, 3, 1, 1, -1, 3, 1, -1, 1, 1,
    -1, 3, 1, 1, -1, -3, 3, -1, 1, 1, 3, -1, 1, -1, 1, 1, -1, 3,
    1, 1, -1, 1, 3, 3, 1, 5, 3, 3, 1, -1, 1, 1, -1, 3, 1, 1, -1,
)  # fmt: skip
_EULER_OCTANTS = (
    (2, 1, 11, 10, 5, 4, 14),
    (0, 9, 3, 12, 1, 10, 4),
    (8, 7, 17, 16, 5, 4, 14),
    (6, 15, 7, 16, 3, 12, 4),
    (20, 23, 19, 22, 11, 14, 10),
    (18, 21, 9, 12, 19, 22, 10),
    (26, 23, 17, 14, 25, 22, 16),
    (24, 25, 15, 16, 21, 22, 12),
)
# Octree of the simple-point labelling: per octant, its cube indices (centre removed, 26
# entries) and the octants to visit next from each.
_OCTREE: tuple[tuple[tuple[int, ...], tuple[tuple[int, ...], ...]], ...] = (
    ((0, 1, 3, 4, 9, 10, 12), ((), (2,), (3,), (2, 3, 4), (5,), (2, 5, 6), (3, 5, 7))),
    ((1, 4, 10, 2, 5, 11, 13), ((1,), (1, 3, 4), (1, 5, 6), (), (4,), (6,), (4, 6, 8))),
    ((3, 4, 12, 6, 7, 14, 15), ((1,), (1, 2, 4), (1, 5, 7), (), (4,), (7,), (4, 7, 8))),
    ((4, 5, 13, 7, 15, 8, 16), ((1, 2, 3), (2,), (2, 6, 8), (3,), (3, 7, 8), (), (8,))),
    ((9, 10, 12, 17, 18, 20, 21), ((1,), (1, 2, 6), (1, 3, 7), (), (6,), (7,), (6, 7, 8))),
    ((10, 11, 13, 18, 21, 19, 22), ((1, 2, 5), (2,), (2, 4, 8), (5,), (5, 7, 8), (), (8,))),
    ((12, 14, 15, 20, 21, 23, 24), ((1, 3, 5), (3,), (3, 4, 8), (5,), (5, 6, 8), (), (8,))),
    ((13, 15, 16, 21, 22, 24, 25), ((2, 4, 6), (3, 4, 7), (4,), (5, 6, 7), (6,), (7,), ())),
)
_FIRST_OCTANT = {
    **dict.fromkeys((0, 1, 3, 4, 9, 10, 12), 1),
    **dict.fromkeys((2, 5, 11, 13), 2),
    **dict.fromkeys((6, 7, 14, 15), 3),
    **dict.fromkeys((8, 16), 4),
    **dict.fromkeys((17, 18, 20, 21), 5),
    **dict.fromkeys((19, 22), 6),
    **dict.fromkeys((23, 24), 7),
    25: 8,
}


def _is_euler_invariant(cube: list[int]) -> bool:
    lut = [0] * 256
    lut[1::2] = _EULER_ODD
    euler = 0
    for octant in _EULER_OCTANTS:
        n = 1
        for j, idx in enumerate(octant):
            if cube[idx] == 1:
                n |= 1 << (7 - j)
        euler += lut[n]
    return euler == 0


def _octree_labeling(octant: int, label: int, cube: list[int]) -> None:
    indices, next_octants = _OCTREE[octant - 1]
    for idx, nxt in zip(indices, next_octants, strict=True):
        if cube[idx] == 1:
            cube[idx] = label
            for o in nxt:
                _octree_labeling(o, label, cube)


def _is_simple_point(cube27: list[int]) -> bool:
    cube = cube27[:13] + cube27[14:]
    label = 2
    for i in range(26):
        if cube[i] == 1:
            _octree_labeling(_FIRST_OCTANT[i], label, cube)
            label += 1
            if label - 2 >= 2:
                return False
    return True


def _is_endpoint(cube27: list[int]) -> bool:
    return sum(cube27) == 2


def deletable_table() -> np.ndarray:
    """``(256,) uint8``: 1 where a foreground pixel with that 8-neighbourhood may be deleted
    (Lee's three tests on a single plane: not an end point, Euler invariant, simple)."""
    table = np.zeros(256, dtype=np.uint8)
    for index in range(256):
        cube = _cube_of(index)
        if (
            not _is_endpoint(cube)
            and _is_euler_invariant(list(cube))
            and _is_simple_point(list(cube))
        ):
            table[index] = 1
    table.setflags(write=False)
    return table


def simple_table() -> np.ndarray:
    """``(256,) uint8``: 1 where a foreground pixel with that 8-neighbourhood is simple (its
    deletion keeps the neighbourhood's connectivity): the sequential re-check's test."""
    table = np.zeros(256, dtype=np.uint8)
    for index in range(256):
        if _is_simple_point(_cube_of(index)):
            table[index] = 1
    table.setflags(write=False)
    return table


def _cube_of(index: int) -> list[int]:
    """The reference's 27-entry neighbourhood of a single-plane pixel with neighbours ``index``."""
    cube = [0] * 27
    cube[13] = 1
    for k, (dr, dc) in enumerate(_OFFSETS):
        if index >> k & 1:
            cube[9 + 3 * (dc + 1) + (dr + 1)] = 1
    return cube


_DELETABLE = deletable_table()
_SIMPLE = simple_table()


@numba.njit(cache=True, nogil=True)
def _neighbourhood(flat: np.ndarray, p: int, w: int) -> int:
    """Table index of the 8-neighbourhood of flat pixel ``p`` of a ``w`` wide image."""
    up = p - w
    down = p + w
    return int(
        np.int64(flat[up - 1])
        | np.int64(flat[up]) << 1
        | np.int64(flat[up + 1]) << 2
        | np.int64(flat[p - 1]) << 3
        | np.int64(flat[p + 1]) << 4
        | np.int64(flat[down - 1]) << 5
        | np.int64(flat[down]) << 6
        | np.int64(flat[down + 1]) << 7
    )


@numba.njit(cache=True, nogil=True)
def _thin_padded(
    flat: np.ndarray, h: int, w: int, deletable: np.ndarray, simple: np.ndarray
) -> None:
    """Lee's loop on a 0/1 uint8 ``(h, w)`` image (``flat``: its pixels in raster order)
    padded with one pixel of background, in place.

    Only the *front* is visited: foreground pixels with a background 4-neighbour, kept as flat
    indices in raster order (the reference's visiting order). A pixel off the front has
    foreground on all four sides, so it is a border point of no direction and cannot be a
    candidate; it joins the front when a 4-neighbour is deleted. The reference scans the whole
    image on each of its ~100 passes; the front is a few hundred pixels.
    """
    on_front = np.zeros(h * w, dtype=np.uint8)
    front = np.empty(h * w, dtype=np.int64)
    n_front = 0
    for r in range(1, h - 1):
        for c in range(1, w - 1):
            p = r * w + c
            if flat[p] == 1 and (
                flat[p - w] == 0 or flat[p + w] == 0 or flat[p - 1] == 0 or flat[p + 1] == 0
            ):
                front[n_front] = p
                on_front[p] = 1
                n_front += 1
    cand = np.empty(h * w, dtype=np.int64)
    added = np.empty(h * w, dtype=np.int64)
    merged = np.empty(h * w, dtype=np.int64)
    steps = np.empty(4, dtype=np.int64)
    steps[0], steps[1], steps[2], steps[3] = -w, w, 1, -1
    unchanged = 0
    while unchanged < 4:
        unchanged = 0
        # The reference's border order for a 2-D image: background above, below, right, left.
        for border in range(4):
            step = steps[border]
            n = 0
            for i in range(n_front):
                p = front[i]
                if flat[p + step] == 0 and deletable[_neighbourhood(flat, p, w)] != 0:
                    cand[n] = p
                    n += 1
            n_added = 0
            changed = False
            for i in range(n):
                p = cand[i]
                if simple[_neighbourhood(flat, p, w)] == 0:
                    continue
                flat[p] = 0
                changed = True
                for k in range(4):
                    q = p + steps[k]
                    if flat[q] == 1 and on_front[q] == 0:
                        on_front[q] = 1
                        added[n_added] = q
                        n_added += 1
            if not changed:
                unchanged += 1
                continue
            n_front = _merge_front(flat, on_front, front, n_front, added, n_added, merged)


@numba.njit(cache=True, nogil=True)
def _insertion_sort(a: np.ndarray) -> None:
    """Sort in place: the newly exposed pixels of a pass are few and nearly in raster order
    (neighbours of candidates visited in raster order), and numba compiles this in a fraction
    of the time ``np.sort`` takes."""
    for i in range(1, a.shape[0]):
        v = a[i]
        j = i - 1
        while j >= 0 and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@numba.njit(cache=True, nogil=True)
def _merge_front(
    flat: np.ndarray,
    on_front: np.ndarray,
    front: np.ndarray,
    n_front: int,
    added: np.ndarray,
    n_added: int,
    merged: np.ndarray,
) -> int:
    """The front without its deleted pixels, merged with the newly exposed ones, in raster
    order (written back into ``front``); returns its new length."""
    new = added[:n_added]
    _insertion_sort(new)
    i = 0
    j = 0
    m = 0
    while i < n_front or j < n_added:
        if j >= n_added or (i < n_front and front[i] < new[j]):
            p = front[i]
            i += 1
        else:
            p = new[j]
            j += 1
        if flat[p] == 0:
            on_front[p] = 0
            continue
        merged[m] = p
        m += 1
    for i in range(m):
        front[i] = merged[i]
    return m


def thin_lee_compiled(mask: np.ndarray) -> np.ndarray:
    """Lee's thinning of a 2-D mask (non-zero = foreground); equal to
    ``skimage.morphology.skeletonize(mask > 0, method="lee")``.

    Returns
    -------
    (H, W) bool array
    """
    h, w = mask.shape
    padded = np.zeros((h + 2, w + 2), dtype=np.uint8)
    padded[1:-1, 1:-1] = mask > 0
    _thin_padded(padded.reshape(-1), h + 2, w + 2, _DELETABLE, _SIMPLE)
    return padded[1:-1, 1:-1].astype(bool)
