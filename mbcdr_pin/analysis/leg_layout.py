"""The leg's attachment-site patterns for the layout search (thigh, shank, heel, toe)."""

from __future__ import annotations

import itertools

from .layout import Site

__all__ = ["default_sites"]


#: The foot's two sites of the patient generator's URDF: its ``toe`` and ``heel`` frames.
TOE = Site("toe", "toe", "point")
HEEL = Site("heel", "heel", "point")


def default_sites(thigh: str = "thigh", shank: str = "shank", toe: Site = TOE,
                  heel: Site = HEEL) -> list[tuple[Site, ...]]:
    """Site patterns tried by :func:`design_layout` for a thigh-shank-foot leg.

    Two cables on the foot (toe and heel) give the ankle both signs, and two on the
    thigh or shank (front and back) give the knee and the hip both signs.

    Args:
        thigh, shank: the link names of the two long segments.
        toe, heel: the foot's two sites (default: the ``toe`` and ``heel`` frames of
            the patient generator's URDF).
    """
    patterns: list[tuple[Site, ...]] = []
    for (l0, l1), (s0, s1) in itertools.product(
            [(thigh, shank), (shank, shank), (thigh, thigh)],
            [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (-1.0, -1.0)]):
        if l0 == l1 and s0 == s1:
            continue
        name0 = f"{_short(l0)}_{'front' if s0 > 0 else 'back'}"
        name1 = f"{_short(l1)}_{'front' if s1 > 0 else 'back'}"
        if name0 == name1:
            continue
        patterns.append((Site(name0, l0, "along", s0), Site(name1, l1, "along", s1),
                         toe, heel))
    return patterns


def _short(link: str) -> str:
    for word in ("thigh", "shank", "upperleg", "lowerleg"):
        if word in link:
            return {"upperleg": "thigh", "lowerleg": "shank"}.get(word, word)
    return link
