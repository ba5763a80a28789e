"""Typed registries of named things (courses, wheelchairs, disabilities, generators)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Generic, TypeVar

from lad.core.errors import NotFoundError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to objects that rejects duplicate names and explains unknown ones.

    Example:
        >>> shapes = Registry[int]("shape")
        >>> shapes.register("square", 4)
        >>> shapes.get("square")
        4
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, T] = {}

    def register(self, name: str, item: T, *, replace: bool = False) -> None:
        """Add ``item`` under ``name``; a name may be registered once only, unless ``replace`` (then ``item``
        takes the place of the one registered under ``name``, if any)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string, got {name!r}")
        if name in self._items and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._items[name] = item

    def get(self, name: str) -> T:
        """Return the item called ``name`` or raise :class:`NotFoundError` listing the known names."""
        try:
            return self._items[name]
        except KeyError:
            known = ", ".join(sorted(self._items)) or "none"
            raise NotFoundError(f"unknown {self.kind} {name!r}; known: {known}") from None

    def names(self) -> list[str]:
        """Registered names, in registration order."""
        return list(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)
