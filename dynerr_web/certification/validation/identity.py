"""What a validation report validated: the software's identity, the installation's, and the
installation checks.

The software identity is the analysis package's (:func:`analysis.validation.software_identity`:
version, ``git describe``, a hash of its sources, Python and numpy/scipy/pandas) plus a hash of
the web code (``dynerr_web/**/*.py`` and the templates) and the versions of the libraries that
draw and sign the report. Its SHA-256 (over everything but ``git`` and ``platform``, which
change without the code changing) is what a later run is compared with.
"""

from __future__ import annotations

import hashlib
import platform
import socket
import uuid
from dataclasses import dataclass
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from django.conf import settings
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.db import DEFAULT_DB_ALIAS, connections

from analysis.validation import software_identity as analysis_identity
from analysis.validation.report import tree_sha256
from dynerr_web.certification import signing
from dynerr_web.core.canonical import canonical_json
from dynerr_web.core.pdf_fonts import register_fonts

__all__ = [
    "InstallationCheck",
    "installation_checks",
    "installation_identity",
    "software_identity",
    "software_sha256",
]

_WEB_DIR = Path(__file__).resolve().parents[2]
_TEMPLATES_DIR = _WEB_DIR.parent / "templates"
_LIBRARIES = ("django", "reportlab", "pyhanko", "cryptography", "xmlschema", "psycopg")
#: Keys left out of the identity's hash: they change without the code changing.
_NOT_HASHED = ("git", "platform")


def _version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return ""


@cache
def software_identity() -> dict[str, str]:
    """The analysis identity plus ``web_sha256`` (web code and templates) and library versions."""
    out = dict(analysis_identity())
    h = hashlib.sha256()
    h.update(tree_sha256(_WEB_DIR, "*.py").encode())
    if _TEMPLATES_DIR.is_dir():
        h.update(tree_sha256(_TEMPLATES_DIR, "*.html").encode())
    out["web_sha256"] = h.hexdigest()
    for lib in _LIBRARIES:
        out[lib] = _version(lib)
    return out


def software_sha256(identity: dict[str, str] | None = None) -> str:
    """SHA-256 of the canonical JSON of `identity` (default this process's) without
    :data:`_NOT_HASHED`."""
    ident = software_identity() if identity is None else identity
    body = {k: v for k, v in ident.items() if k not in _NOT_HASHED}
    return hashlib.sha256(canonical_json(body)).hexdigest()


def installation_identity() -> dict[str, str]:
    """Which installation ran it: the lab, the site address, the host and the database."""
    conn = connections[DEFAULT_DB_ALIAS]
    db = conn.settings_dict
    return {
        "lab": settings.LAB_NAME,
        "site_url": settings.SITE_URL,
        "host": socket.gethostname(),
        "environment": getattr(settings, "DYNERR_ENV", ""),
        "database": f"{conn.vendor}:{db.get('NAME')}@{db.get('HOST') or 'local'}",
        "python": platform.python_version(),
    }


@dataclass(frozen=True)
class InstallationCheck:
    """One check of the installation: ``name``, ``passed`` and what was found (``detail``)."""

    name: str
    passed: bool
    detail: str

    def to_dict(self) -> dict:
        return {"name": self.name, "pass": self.passed, "detail": self.detail}


def _migrations() -> InstallationCheck:
    from django.db.migrations.executor import MigrationExecutor

    executor = MigrationExecutor(connections[DEFAULT_DB_ALIAS])
    plan = executor.migration_plan(executor.loader.graph.leaf_nodes())
    if plan:
        names = ", ".join(f"{m.app_label}.{m.name}" for m, _back in plan[:5])
        return InstallationCheck("migrations", False, f"{len(plan)} not applied: {names}")
    return InstallationCheck("migrations", True, "all applied")


def _database() -> InstallationCheck:
    with connections[DEFAULT_DB_ALIAS].cursor() as cur:
        cur.execute("SELECT 1")
        ok = cur.fetchone() == (1,)
    return InstallationCheck("database", ok, connections[DEFAULT_DB_ALIAS].vendor)


def _storage() -> InstallationCheck:
    name = default_storage.save(f"validation/.probe-{uuid.uuid4().hex}", ContentFile(b"probe"))
    try:
        with default_storage.open(name, "rb") as fh:
            ok = fh.read() == b"probe"
    finally:
        default_storage.delete(name)
    return InstallationCheck("storage", ok, "a file written, read back and removed")


def _fonts() -> InstallationCheck:
    register_fonts()
    return InstallationCheck("fonts", True, "DejaVu Sans, Bold and Mono registered")


def _signing_key() -> InstallationCheck:
    return InstallationCheck(
        "signing key", True, f"lab certificate SHA-256 {signing.lab_certificate_sha256()}"
    )


def installation_checks() -> tuple[InstallationCheck, ...]:
    """Migrations applied, database reachable, storage writable, PDF fonts and signing key."""
    out = []
    for name, check in (
        ("migrations", _migrations),
        ("database", _database),
        ("storage", _storage),
        ("fonts", _fonts),
        ("signing key", _signing_key),
    ):
        try:
            out.append(check())
        except Exception as err:  # a check that cannot run is a failed check, said in words
            out.append(InstallationCheck(name, False, f"{type(err).__name__}: {err}"))
    return tuple(out)
