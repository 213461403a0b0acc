"""Deeply immutable, hashable forms of TOML/JSON-like values (for records such as ``Scenario``)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from .validation import strict_keywords


@strict_keywords
class FrozenMap(Mapping[str, Any]):
    """A read-only, hashable mapping whose values are frozen too (see :func:`freeze`).

    Compares equal to any mapping with the same items; ``dict(m)`` gives a plain (shallow) copy.
    """

    __slots__ = ("_items", "_hash")

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        self._items: dict[str, Any] = {k: freeze(v) for k, v in (data or {}).items()}
        self._hash: int | None = None

    def __getitem__(self, key: str) -> Any:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(frozenset(self._items.items()))
        return self._hash

    def __repr__(self) -> str:
        return repr(self._items)


def freeze(value: Any) -> Any:
    """``value`` with every mapping as a :class:`FrozenMap`, every list/tuple/array as a tuple.

    Numbers and strings are returned as they are (NumPy scalars as Python numbers).
    """
    if isinstance(value, Mapping):
        return value if isinstance(value, FrozenMap) else FrozenMap(value)
    if isinstance(value, np.ndarray):
        return freeze(value.tolist())
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def thaw(value: Any) -> Any:
    """The plain form of a frozen value: mappings as dicts, tuples as lists (for JSON, TOML)."""
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    return value
