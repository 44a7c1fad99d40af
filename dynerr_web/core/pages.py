"""Page extensions: a higher app adds to a lower app's page without the lower app importing it.

The apps are layered (docs/ARCHITECTURE.md): a lower app never imports a higher one. When a
lower app's page shows what a higher app knows — the device page lists the device's
certificates, the run page says how σ stands against the device's tolerances — the lower view
asks this registry for the context of its page by name, and the higher app registers the
provider in its ``AppConfig.ready()``::

    # certificates/apps.py, in ready()
    pages.register_page_context("devices.device_detail", device_certificates_context)

    # devices/views.py
    ctx.update(pages.page_context("devices.device_detail", device=device))

A provider takes the keyword arguments the page passes and returns a dict merged into the
view's context. Two providers giving the same key is a programming error and raises: no
provider silently hides another's figure. A page with no provider gets an empty dict.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["page_context", "page_context_providers", "register_page_context"]

ContextProvider = Callable[..., dict[str, Any]]

_PROVIDERS: dict[str, list[ContextProvider]] = {}


def register_page_context(page: str, provider: ContextProvider) -> None:
    """Add ``provider`` to ``page`` (idempotent: registering the same function twice is a no-op,
    so a repeated ``ready()`` does not double the work)."""
    providers = _PROVIDERS.setdefault(page, [])
    if provider not in providers:
        providers.append(provider)


def page_context_providers(page: str) -> tuple[ContextProvider, ...]:
    """The providers registered for ``page``, in registration order."""
    return tuple(_PROVIDERS.get(page, ()))


def page_context(page: str, **objects: Any) -> dict[str, Any]:
    """The merged context every provider of ``page`` gives for ``objects``."""
    out: dict[str, Any] = {}
    for provider in _PROVIDERS.get(page, ()):
        extra = provider(**objects)
        clash = out.keys() & extra.keys()
        if clash:
            raise KeyError(f"page {page!r}: context keys {sorted(clash)} given twice")
        out.update(extra)
    return out
