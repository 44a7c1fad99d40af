from .audit import audit_context


class AuditActorMiddleware:
    """Attributes the changes a request makes to its user."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        user = getattr(request, "user", None)
        actor = user if user is not None and user.is_authenticated else None
        with audit_context(actor=actor):
            return self.get_response(request)


class RequestSizeLimitMiddleware:
    """Refuses a request body larger than DYNERR_MAX_REQUEST_MB before anything reads it.

    Each uploaded file is also checked against DYNERR_MAX_UPLOAD_MB by the upload services;
    this stops an oversized body from being spooled to disk at all. A request from nobody
    signed in (no session, no valid API token) may carry DYNERR_MAX_PUBLIC_REQUEST_MB at
    most: the CSRF check parses a POST body before any view or login check runs, so without
    this anyone could make the server spool the full limit (the public verification page
    takes a PDF of at most 20 MB). It sits after AuthenticationMiddleware, which reads no body.
    """

    def __init__(self, get_response):
        from django.conf import settings

        self.get_response = get_response
        self.limit = int(settings.DYNERR_MAX_REQUEST_MB) * 1024 * 1024
        self.public_limit = min(
            self.limit, int(settings.DYNERR_MAX_PUBLIC_REQUEST_MB) * 1024 * 1024
        )

    def __call__(self, request):
        try:
            length = int(request.META.get("CONTENT_LENGTH") or 0)
        except ValueError:
            length = 0
        limit = self.limit
        if length > self.public_limit and not _signed_in(request):
            limit = self.public_limit
        if length > limit:
            from django.http import HttpResponse
            from django.utils.translation import gettext as _

            return HttpResponse(
                _("The request is larger than %(mb)d MB; split the upload.")
                % {"mb": limit // (1024 * 1024)},
                status=413,
                content_type="text/plain; charset=utf-8",
            )
        return self.get_response(request)


def _signed_in(request) -> bool:
    """A session user, or an active user's API token (DRF checks tokens only in the view)."""
    user = getattr(request, "user", None)
    if user is not None and user.is_authenticated:
        return True
    words = request.META.get("HTTP_AUTHORIZATION", "").split()
    if len(words) != 2 or words[0].lower() != "token":
        return False
    from rest_framework.authtoken.models import Token

    return Token.objects.filter(key=words[1], user__is_active=True).exists()


class SecurityHeadersMiddleware:
    """Content-Security-Policy and Permissions-Policy on every response.

    The pages load their scripts from our own static files (plotly.js included, no CDN) and
    carry no inline script or event handler, so ``script-src 'self'`` holds; JSON for the
    plots travels in ``<script type="application/json">`` (``json_script``), which is data,
    not code. Styles allow 'unsafe-inline' because plotly.js writes style attributes and a
    <style> element at run time. ``request.csp_nonce`` is a fresh nonce per request, allowed
    in ``script-src`` for a template that must inline a script (``nonce="{{ request.csp_nonce
    }}"``). A response that already has a policy (a view's own) keeps it.
    """

    PERMISSIONS_POLICY = ", ".join(
        f"{feature}=()"
        for feature in (
            "accelerometer",
            "autoplay",
            "camera",
            "display-capture",
            "encrypted-media",
            "fullscreen",
            "geolocation",
            "gyroscope",
            "magnetometer",
            "microphone",
            "midi",
            "payment",
            "picture-in-picture",
            "publickey-credentials-get",
            "screen-wake-lock",
            "serial",
            "usb",
            "xr-spatial-tracking",
        )
    )

    def __init__(self, get_response):
        self.get_response = get_response

    @staticmethod
    def policy(nonce: str) -> str:
        return "; ".join(
            (
                "default-src 'self'",
                f"script-src 'self' 'nonce-{nonce}'",
                "style-src 'self' 'unsafe-inline'",
                "img-src 'self' data: blob:",
                "font-src 'self' data:",
                "connect-src 'self'",
                "worker-src 'self' blob:",
                "object-src 'none'",
                "base-uri 'self'",
                "form-action 'self'",
                "frame-ancestors 'none'",
            )
        )

    def __call__(self, request):
        import secrets

        request.csp_nonce = secrets.token_urlsafe(16)
        response = self.get_response(request)
        response.headers.setdefault("Content-Security-Policy", self.policy(request.csp_nonce))
        response.headers.setdefault("Permissions-Policy", self.PERMISSIONS_POLICY)
        return response


class HealthzMiddleware:
    """Answers ``GET /healthz`` first, before the host check and the HTTPS redirect.

    The container healthcheck calls ``http://127.0.0.1:8000/healthz``: a Host that is not in
    ALLOWED_HOSTS and plain HTTP, which production otherwise refuses (400) or redirects (301).
    The answer says only whether the database answers, so it is safe to give to any host.
    """

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        if request.path_info != "/healthz" or request.method not in ("GET", "HEAD"):
            return self.get_response(request)
        from django.db import connection
        from django.http import JsonResponse

        try:
            with connection.cursor() as cur:
                cur.execute("SELECT 1")
        except Exception as exc:  # the database is down: unhealthy, said plainly
            return JsonResponse({"status": "error", "database": type(exc).__name__}, status=503)
        return JsonResponse({"status": "ok"})


class ServiceUnavailableMiddleware:
    """A lost database or an unwritable storage (``core.unavailable``) answers 503: the lab's
    error page in a browser, ``{"detail", "code"}`` JSON under ``/api/`` (what the DRF
    handler has not answered already), both with ``Retry-After``. Any other exception is left
    to Django (a 500). The page is drawn without the database (no user, no menu)."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        return self.get_response(request)

    def process_exception(self, request, exception):
        from django.http import HttpResponse, JsonResponse
        from django.template.loader import render_to_string

        from .unavailable import RETRY_AFTER_S, unavailable

        outage = unavailable(exception)
        if outage is None:
            return None
        code, message = outage
        resp: HttpResponse
        if request.path.startswith("/api/"):
            resp = JsonResponse({"detail": message, "code": code}, status=503)
        else:
            html = render_to_string("503.html", {"message": message, "code": code})
            resp = HttpResponse(html, status=503)
        resp["Retry-After"] = str(RETRY_AFTER_S)
        return resp
