"""A real local HTTP receiver for the webhook tests (``http.server`` on 127.0.0.1), and the
certificate tests' signing key and users.

Webhooks never reach loopback; while a receiver runs, its own ``127.0.0.1:PORT`` (and only
that) is in ``DYNERR_WEBHOOK_LOOPBACK_ALLOWED``, the test-only setting production refuses."""

from __future__ import annotations

import http.server
import socket
import threading

import pytest
from django.conf import settings
from django.test import override_settings

from tests.web.certification.conftest import (  # noqa: F401  (fixtures)
    _signing_settings,
    lead,
    operator,
    signing_key,
)


class Receiver:
    """Records each POST (path, headers, body) and answers the next scripted status."""

    def __init__(self, statuses=(), *, allowed: bool = True):
        self.requests: list[dict] = []
        self.statuses = list(statuses)
        receiver = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                receiver.requests.append(
                    {"path": self.path, "headers": dict(self.headers), "body": body}
                )
                code = receiver.statuses.pop(0) if receiver.statuses else 200
                self.send_response(code)
                self.send_header("Content-Length", "2")
                self.end_headers()
                self.wfile.write(b"ok")

            def log_message(self, *args):
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self.url = f"http://127.0.0.1:{self.port}/hook"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._allowed = override_settings(
            DYNERR_WEBHOOK_LOOPBACK_ALLOWED=[
                *settings.DYNERR_WEBHOOK_LOOPBACK_ALLOWED,
                *([f"127.0.0.1:{self.port}"] if allowed else []),
            ]
        )

    def __enter__(self):
        self._allowed.enable()
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self._allowed.disable()
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(5)


@pytest.fixture
def receiver():
    with Receiver() as r:
        yield r


class FakeDNS:
    """``socket.getaddrinfo`` answering ``names[host]`` for the names a test sets (other
    hosts resolve as usual) and counting each lookup of those names: the test can change an
    answer between registration and delivery (DNS rebinding)."""

    def __init__(self, real):
        self.names: dict[str, list[str]] = {}
        self.lookups: list[str] = []
        self._real = real

    def __call__(self, host, port, family=0, type=0, proto=0, flags=0):
        if host not in self.names:
            return self._real(host, port, family, type, proto, flags)
        self.lookups.append(host)
        out = []
        for address in self.names[host]:
            fam = socket.AF_INET6 if ":" in address else socket.AF_INET
            sockaddr = (address, port, 0, 0) if fam == socket.AF_INET6 else (address, port)
            out.append((fam, socket.SOCK_STREAM, 6, "", sockaddr))
        return out


@pytest.fixture
def dns(monkeypatch):
    fake = FakeDNS(socket.getaddrinfo)
    fake.names["lims.example"] = ["93.184.215.14"]
    monkeypatch.setattr(socket, "getaddrinfo", fake)
    return fake
