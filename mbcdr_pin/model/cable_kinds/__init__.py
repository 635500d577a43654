"""The kinds of cable, one file each (:mod:`.base` holds the segment mathematics).

Importing this package declares the built-in kinds: :mod:`.straight` and :mod:`.routed`.
"""

from . import routed, straight
from .base import Cable, CablePoint, kind_for, kinds, register
from .routed import RoutedCable
from .straight import StraightCable

__all__ = ["Cable", "CablePoint", "RoutedCable", "StraightCable", "kind_for", "kinds",
           "register", "routed", "straight"]
