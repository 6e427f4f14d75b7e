"""Garment classes and the names of their semantic parts.

The parts are the places every fold of the paper's plans picks or places at. They are shared by
the synthetic garment generator (ground truth), the skeleton indexer (the ``part`` of canonical
nodes), the proposal matcher and the oracle operator.

Left and right are the viewer's: with the garment's "up" end (neck or waist) pointing to image
-y, ``left_*`` is the part at smaller image x. Pixel coordinates are ``(x, y)`` [px], x to the
right, y down, everywhere in foldtree.
"""

from __future__ import annotations

from enum import StrEnum

from skeleton.errors import InputError


class GarmentClass(StrEnum):
    SHORT_SLEEVE_TOP = "short_sleeve_top"
    LONG_SLEEVE_TOP = "long_sleeve_top"
    TROUSERS = "trousers"
    SHORTS = "shorts"
    SKIRT = "skirt"


#: Semantic parts per class, in canonical order: the canonical node index of a part is its
#: position in this tuple (extra, non-canonical nodes come after).
PARTS: dict[GarmentClass, tuple[str, ...]] = {
    GarmentClass.SHORT_SLEEVE_TOP: ("neck", "left_sleeve_end", "right_sleeve_end", "chest", "hem"),
    GarmentClass.LONG_SLEEVE_TOP: ("neck", "left_sleeve_end", "right_sleeve_end", "chest", "hem"),
    GarmentClass.TROUSERS: ("waist", "left_leg_end", "right_leg_end", "crotch"),
    GarmentClass.SHORTS: ("waist", "left_leg_end", "right_leg_end", "crotch"),
    GarmentClass.SKIRT: ("waist", "hem"),
}

#: The classes that are tops (their parts are the same; only the sleeves' length differs).
TOP_CLASSES = frozenset({GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP})


def garment_family(cls: GarmentClass | None) -> str:
    """``"top"``, ``"legged"`` or ``"skirt"``: the families the class rules and the outline
    fit tell apart first (the classes of one family differ by a sleeve's or a leg's length).
    ``None`` is a top whose sleeves are not yet measured."""
    if cls is None or cls in TOP_CLASSES:
        return "top"
    return "legged" if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS) else "skirt"


def parse_garment_class(value: str) -> GarmentClass:
    """Parse a class name given by a user, accepting ``-`` for ``_`` and any case."""
    key = value.strip().lower().replace("-", "_").replace(" ", "_")
    try:
        return GarmentClass(key)
    except ValueError:
        valid = ", ".join(c.value for c in GarmentClass)
        raise InputError(f"unknown garment class {value!r}; valid classes: {valid}") from None
