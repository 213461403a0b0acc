"""Comparisons of controllers on one robot: the controllers compared by default."""

from __future__ import annotations

#: Controllers compared by ``ftnn compare`` by default (and by ``examples/panda_compare.py``).
COMPARE_DEFAULT = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")
