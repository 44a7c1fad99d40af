"""Hooks: how an app lower in the layering asks a question that a higher app answers.

A lower app declares a :class:`Hook` (what it asks, and what an answer is); a higher app
connects a function to it in its ``AppConfig.ready()``; the lower app calls the connected
functions without importing the higher one. With nothing connected, a hook has no answers
and the caller keeps its own default (an app may be left out of ``INSTALLED_APPS``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

__all__ = ["Hook"]


class Hook:
    """An ordered set of functions connected by higher apps.

    Parameters
    ----------
    name : str
        ``<app>.<question>``, for messages.
    """

    def __init__(self, name: str):
        self.name = name
        self._receivers: list[Callable] = []

    def connect(self, fn: Callable) -> Callable:
        """Connect ``fn`` (once: connecting it again changes nothing). Returns ``fn``."""
        if fn not in self._receivers:
            self._receivers.append(fn)
        return fn

    def disconnect(self, fn: Callable) -> None:
        if fn in self._receivers:
            self._receivers.remove(fn)

    def __iter__(self) -> Iterator[Callable]:
        return iter(tuple(self._receivers))

    def __len__(self) -> int:
        return len(self._receivers)

    def __repr__(self) -> str:
        return f"<Hook {self.name}: {len(self)} connected>"
