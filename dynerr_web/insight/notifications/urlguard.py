"""Where a webhook may point: no server-side request forgery through a subscriber's URL.

A URL is vetted when it is registered or changed and again before every delivery
(:func:`vet_url`): the scheme is ``https`` (``http`` too outside production,
``DYNERR_WEBHOOK_ALLOW_HTTP``), the host is resolved and refused when **any** of its
addresses is not a public one (private, loopback, link-local, multicast, reserved,
unspecified, shared or otherwise not global: :func:`address_problem`). The delivery then
connects to the address that was vetted, not to a second resolution of the name (a DNS
rebinding answer between the check and the connection cannot send it elsewhere), while the
``Host`` header, TLS SNI and certificate check keep the URL's host name.

Only ``DYNERR_WEBHOOK_LOOPBACK_ALLOWED`` ("127.0.0.1:PORT" entries, the test suite's own
receiver; production refuses to start with it set) lets a loopback address through.
"""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass
from urllib.parse import urlsplit

from django.conf import settings
from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _
from django.utils.translation import gettext_lazy

KIND_WORDS = {
    "unspecified": gettext_lazy("an unspecified"),
    "loopback": gettext_lazy("a loopback"),
    "link-local": gettext_lazy("a link-local"),
    "multicast": gettext_lazy("a multicast"),
    "reserved": gettext_lazy("a reserved"),
    "private": gettext_lazy("a private"),
    "non-public": gettext_lazy("a non-public"),
}

__all__ = ["Target", "address_problem", "resolve", "vet_url"]


@dataclass(frozen=True)
class Target:
    """A vetted webhook URL: where to connect (``address``) and what to name (``host``)."""

    scheme: str
    host: str  # the URL's host name (IDNA ASCII, no brackets): Host header, SNI, certificate
    port: int
    path: str  # path and query, as sent in the request line
    address: str  # the vetted IP address the connection goes to


def resolve(host: str, port: int) -> list[str]:
    """Every address ``host`` resolves to (IPv4 and IPv6), in the resolver's order."""
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    return list(dict.fromkeys(str(info[4][0]).split("%")[0] for info in infos))


def address_problem(address: str) -> str | None:
    """Why ``address`` is not a public address a webhook may reach, or None when it is.

    The words name the class (``ipaddress`` properties): "unspecified", "loopback",
    "link-local", "multicast", "reserved", "private", or "non-public" for what is none of
    these but still not globally routable (e.g. 100.64.0.0/10). An IPv4-mapped IPv6 address
    (``::ffff:127.0.0.1``) is judged as the IPv4 address it carries.
    """
    ip = ipaddress.ip_address(address)
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    for kind, flag in (
        ("unspecified", ip.is_unspecified),
        ("loopback", ip.is_loopback),
        ("link-local", ip.is_link_local),
        ("multicast", ip.is_multicast),
        ("reserved", ip.is_reserved),
        ("private", ip.is_private),
        ("non-public", not ip.is_global),
    ):
        if flag:
            return kind
    return None


def _loopback_allowed(address: str, port: int) -> bool:
    allowed = getattr(settings, "DYNERR_WEBHOOK_LOOPBACK_ALLOWED", ())
    return (
        not settings.PROD
        and bool(allowed)
        and ipaddress.ip_address(address).is_loopback
        and f"{address}:{port}" in allowed
    )


def _refused(message: str, code: str, **params) -> ValidationError:
    return ValidationError({"url": ValidationError(message % params, code=code)})


def vet_url(url: str) -> Target:
    """The :class:`Target` of a webhook URL, or ``ValidationError`` on ``url`` with a code:
    ``webhook_scheme``, ``webhook_https_required``, ``webhook_bad_url``,
    ``webhook_unresolvable`` or ``webhook_address_refused``."""
    try:
        parts = urlsplit(url or "")
        scheme = parts.scheme.lower()
        host = parts.hostname or ""
        port = parts.port
    except ValueError:
        raise _refused(_("The webhook URL cannot be read."), "webhook_bad_url") from None
    if scheme not in {"http", "https"}:
        raise _refused(
            _("Webhook URLs must start with https:// (not %(scheme)s)."),
            "webhook_scheme",
            scheme=scheme or "—",
        )
    if scheme == "http" and not settings.DYNERR_WEBHOOK_ALLOW_HTTP:
        raise _refused(_("Webhook URLs must use https:// in production."), "webhook_https_required")
    if not host or parts.username is not None or parts.password is not None:
        raise _refused(
            _("The webhook URL needs a host name and no user name or password in it."),
            "webhook_bad_url",
        )
    try:
        host = host.encode("idna").decode("ascii")
    except UnicodeError:
        raise _refused(_("The webhook URL cannot be read."), "webhook_bad_url") from None
    port = port or (443 if scheme == "https" else 80)
    try:
        addresses = resolve(host, port)
    except (OSError, UnicodeError):
        addresses = []
    if not addresses:
        raise _refused(
            _("The webhook host %(host)s cannot be resolved."), "webhook_unresolvable", host=host
        )
    for address in addresses:
        kind = address_problem(address)
        if kind and not _loopback_allowed(address, port):
            raise _refused(
                _(
                    "The webhook host %(host)s resolves to %(address)s, %(kind)s address: "
                    "webhooks only reach public addresses."
                ),
                "webhook_address_refused",
                host=host,
                address=address,
                kind=KIND_WORDS[kind],
            )
    path = parts.path or "/"
    if parts.query:
        path += "?" + parts.query
    return Target(scheme=scheme, host=host, port=port, path=path, address=addresses[0])
