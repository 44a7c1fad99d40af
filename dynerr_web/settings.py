"""dynerr settings. Everything that differs between machines comes from the environment.

DYNERR_ENV chooses the defaults: "dev" (make run: SQLite, DEBUG, a filesystem Celery broker),
"test" (pytest), "prod" (the default: nothing insecure is assumed, missing secrets fail loudly).
A value that cannot be understood raises ImproperlyConfigured at start-up, never later.
"""

import os
from pathlib import Path
from typing import Any
from urllib.parse import quote, urlsplit, urlunsplit

import environ
from django.core.exceptions import ImproperlyConfigured
from django.utils.translation import gettext_lazy as _

BASE_DIR = Path(__file__).resolve().parent.parent
VAR_DIR = Path(environ.Env().str("DYNERR_VAR_DIR", default=str(BASE_DIR / "var")))

env = environ.Env()


def _file_or_env(name: str, default: str = "") -> str:
    """Secrets may come from NAME or from a file named by NAME_FILE (Docker/K8s secrets)."""
    path = env.str(f"{name}_FILE", default="")
    if path:
        try:
            return Path(path).read_text().strip()
        except OSError as exc:
            raise ImproperlyConfigured(f"{name}_FILE={path!r} cannot be read: {exc}") from exc
    return env.str(name, default=default)


# pytest (>= 8.2) announces itself in PYTEST_VERSION before any settings are read.
DYNERR_ENV = env.str("DYNERR_ENV", default="test" if "PYTEST_VERSION" in os.environ else "prod")
if DYNERR_ENV not in {"dev", "test", "prod"}:
    raise ImproperlyConfigured(f"DYNERR_ENV must be dev, test or prod, not {DYNERR_ENV!r}")
PROD = DYNERR_ENV == "prod"

DEBUG = env.bool("DEBUG", default=DYNERR_ENV == "dev")
if PROD and DEBUG:
    raise ImproperlyConfigured("DEBUG must not be on when DYNERR_ENV=prod")

SECRET_KEY = _file_or_env("SECRET_KEY")
if not SECRET_KEY:
    if PROD:
        raise ImproperlyConfigured("SECRET_KEY (or SECRET_KEY_FILE) must be set in production")
    SECRET_KEY = "dynerr-insecure-" + DYNERR_ENV + "-key-never-used-in-production-0123456789abcdef"
elif PROD and len(SECRET_KEY) < 50:
    raise ImproperlyConfigured("SECRET_KEY must be at least 50 characters long")

ALLOWED_HOSTS = env.list(
    "ALLOWED_HOSTS", default=[] if PROD else ["localhost", "127.0.0.1", "[::1]", "testserver"]
)
if PROD and not ALLOWED_HOSTS:
    raise ImproperlyConfigured("ALLOWED_HOSTS must be set in production (comma-separated)")

# The audit chain's HMAC key (core.audit): it must not be readable by the database role, so
# it comes from the environment or a secret file, never from the database. Production refuses
# to start without one; rotating it needs the old key to verify older entries (docs).
AUDIT_HMAC_KEY = _file_or_env("AUDIT_HMAC_KEY")
if not AUDIT_HMAC_KEY:
    if PROD:
        raise ImproperlyConfigured(
            "AUDIT_HMAC_KEY (or AUDIT_HMAC_KEY_FILE) must be set in "
            "production: the audit chain's key, kept out of the database"
        )
    AUDIT_HMAC_KEY = "dynerr-insecure-" + DYNERR_ENV + "-audit-hmac-key-never-used-in-production"
elif PROD and len(AUDIT_HMAC_KEY) < 32:
    raise ImproperlyConfigured("AUDIT_HMAC_KEY must be at least 32 characters long")

# Entries from this seq on must carry a MAC. 1 for a new installation; a trail begun before
# core 0004 sets it to the first entry written after that migration (clearing every MAC
# would otherwise pass for an old, unkeyed trail).
AUDIT_MAC_REQUIRED_FROM = env.int("AUDIT_MAC_REQUIRED_FROM", default=1)

CSRF_TRUSTED_ORIGINS = env.list("CSRF_TRUSTED_ORIGINS", default=[])

# Public address used in certificate verification links and QR codes.
SITE_URL = env.str("SITE_URL", default="http://localhost:8000").rstrip("/")

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "whitenoise.runserver_nostatic",
    "django.contrib.staticfiles",
    "django.contrib.humanize",
    "rest_framework",
    "rest_framework.authtoken",
    "drf_spectacular",
    "drf_spectacular_sidecar",
    # The contexts, along the data flow (docs/ARCHITECTURE.md).
    "dynerr_web.core",
    "dynerr_web.rawfiles",
    "dynerr_web.registry",
    "dynerr_web.lab",
    "dynerr_web.testing",
    "dynerr_web.certification",
    "dynerr_web.insight",
]

MIDDLEWARE = [
    # First: the container healthcheck's plain-HTTP 127.0.0.1 request is answered before the
    # host check and the HTTPS redirect.
    "dynerr_web.core.middleware.SecurityHeadersMiddleware",
    "dynerr_web.core.middleware.HealthzMiddleware",
    "django.middleware.security.SecurityMiddleware",
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    "django.middleware.locale.LocaleMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    # Before any process_view (the CSRF check parses POST bodies); needs request.user.
    "dynerr_web.core.middleware.RequestSizeLimitMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    "django.contrib.auth.middleware.LoginRequiredMiddleware",
    "dynerr_web.core.middleware.AuditActorMiddleware",
    # Last, so its process_exception sees a view's exception first: a lost database or a
    # full / read-only storage answers 503 (core.unavailable), not 500.
    "dynerr_web.core.middleware.ServiceUnavailableMiddleware",
]

ROOT_URLCONF = "dynerr_web.urls"
WSGI_APPLICATION = "dynerr_web.wsgi.application"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [BASE_DIR / "templates"],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.template.context_processors.i18n",
                "django.contrib.auth.context_processors.auth",
                "django.contrib.messages.context_processors.messages",
                "dynerr_web.core.context_processors.roles",
            ],
        },
    },
]

DATABASES = {
    "default": env.db("DATABASE_URL", default=f"sqlite:///{VAR_DIR / 'dynerr.sqlite3'}"),
}
# The password may come from a file (compose secret) instead of the URL.
if _db_password := _file_or_env("DATABASE_PASSWORD"):
    DATABASES["default"]["PASSWORD"] = _db_password
DATABASES["default"]["CONN_MAX_AGE"] = env.int("CONN_MAX_AGE", default=0 if not PROD else 60)
# A persistent connection the server closed (database restart, backend killed) is checked
# before a request reuses it and replaced, instead of failing that request (issue 19).
DATABASES["default"]["CONN_HEALTH_CHECKS"] = True
if DATABASES["default"]["ENGINE"] == "django.db.backends.sqlite3":
    # Web server and local worker write concurrently; wait instead of failing with "locked".
    DATABASES["default"].setdefault("OPTIONS", {})["timeout"] = 20
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"


def _with_redis_password(url: str) -> str:
    """``url`` with REDIS_PASSWORD (or the file REDIS_PASSWORD_FILE, a compose secret) as its
    password, when it is a Redis URL that names none: the broker and the cache share one
    password-protected Redis on databases of their own, and no password is written in a URL."""
    password = _file_or_env("REDIS_PASSWORD")
    parts = urlsplit(url)
    if not password or parts.scheme not in {"redis", "rediss"} or parts.password is not None:
        return url
    netloc = f"{parts.username or ''}:{quote(password, safe='')}@{parts.netloc.rpartition('@')[2]}"
    return urlunsplit(parts._replace(netloc=netloc))


# Login-failure and signature lockout counters and the public verification page's throttle
# must be shared by every web process: CACHE_URL=redis://redis:6379/1 in production (required
# there: with one memory per gunicorn worker each worker would allow its own N failures).
CACHES = {
    "default": env.cache_url_config(
        _with_redis_password(env.str("CACHE_URL", default="locmemcache://"))
    )
}
if PROD and (
    not env.str("CACHE_URL", default="")
    or CACHES["default"]["BACKEND"]
    in {
        "django.core.cache.backends.locmem.LocMemCache",
        "django.core.cache.backends.dummy.DummyCache",
    }
):
    raise ImproperlyConfigured(
        "CACHE_URL must name a cache shared by every process in "
        "production (redis://…), not per-process memory"
    )

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.UserAttributeSimilarityValidator"},
    {"NAME": "django.contrib.auth.password_validation.MinimumLengthValidator"},
    {"NAME": "django.contrib.auth.password_validation.CommonPasswordValidator"},
    {"NAME": "django.contrib.auth.password_validation.NumericPasswordValidator"},
]
LOGIN_URL = "login"
DYNERR_LOGIN_MAX_FAILURES = env.int("DYNERR_LOGIN_MAX_FAILURES", default=5)
DYNERR_LOGIN_LOCKOUT_SECONDS = env.int("DYNERR_LOGIN_LOCKOUT_SECONDS", default=900)
# Wrong passwords from one client address, whatever the user names (password spraying).
DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS = env.int(
    "DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS", default=4 * DYNERR_LOGIN_MAX_FAILURES
)
if (
    min(
        DYNERR_LOGIN_MAX_FAILURES,
        DYNERR_LOGIN_LOCKOUT_SECONDS,
        DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS,
    )
    < 1
):
    raise ImproperlyConfigured("login lockout settings must be positive")
LOGIN_REDIRECT_URL = "home"
LOGOUT_REDIRECT_URL = "login"

LANGUAGE_CODE = "en"
LANGUAGES = [("en", _("English")), ("ru", _("Russian"))]
LOCALE_PATHS = [BASE_DIR / "locale"]
TIME_ZONE = env.str("TIME_ZONE", default="UTC")
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
# plotly.js is a committed partial bundle (static/vendor/plotly/README.md: the npm package,
# its version and license), never a CDN nor a download at run time.
STATICFILES_DIRS = [BASE_DIR / "static"]
STATIC_ROOT = Path(env.str("STATIC_ROOT", default=str(VAR_DIR / "staticfiles")))
MEDIA_ROOT = Path(env.str("MEDIA_ROOT", default=str(VAR_DIR / "media")))
MEDIA_URL = "media/"  # never served directly: raw files go through role-checked views

# Raw logs go to Django storage: local disk by default, an S3-compatible store when a bucket
# is configured, so workers on other hosts read the same files.
AWS_STORAGE_BUCKET_NAME = env.str("AWS_STORAGE_BUCKET_NAME", default="")
if AWS_STORAGE_BUCKET_NAME:
    _default_storage = {
        "BACKEND": "storages.backends.s3.S3Storage",
        "OPTIONS": {
            "bucket_name": AWS_STORAGE_BUCKET_NAME,
            "endpoint_url": env.str("AWS_S3_ENDPOINT_URL", default="") or None,
            "access_key": _file_or_env("AWS_ACCESS_KEY_ID") or None,
            "secret_key": _file_or_env("AWS_SECRET_ACCESS_KEY") or None,
            "file_overwrite": False,
            "default_acl": None,
            "querystring_auth": True,
        },
    }
else:
    _default_storage = {"BACKEND": "django.core.files.storage.FileSystemStorage"}
STORAGES = {
    "default": _default_storage,
    # Outside the tests (make run and production alike) collectstatic writes content-hashed
    # names with gzip (and brotli, when the Brotli package is there) copies beside them:
    # WhiteNoise then serves them compressed and cacheable for ten years ("immutable"); a
    # changed file gets a new name. The tests serve the source files as they are, without
    # collectstatic (tests/browser/test_plots_without_webgl.py runs the collected set).
    "staticfiles": {
        "BACKEND": "django.contrib.staticfiles.storage.StaticFilesStorage"
        if DYNERR_ENV == "test"
        else "whitenoise.storage.CompressedManifestStaticFilesStorage"
    },
}

# Upload limits: a 20-minute 1 kHz three-column CSV is about 40 MB.
DYNERR_MAX_UPLOAD_MB = env.int("DYNERR_MAX_UPLOAD_MB", default=100)
if DYNERR_MAX_UPLOAD_MB <= 0:
    raise ImproperlyConfigured("DYNERR_MAX_UPLOAD_MB must be positive")
# A whole request (a run's two logs, or a series of harmonic logs) may hold several files.
DYNERR_MAX_REQUEST_MB = env.int("DYNERR_MAX_REQUEST_MB", default=3 * DYNERR_MAX_UPLOAD_MB)
if DYNERR_MAX_REQUEST_MB < DYNERR_MAX_UPLOAD_MB:
    raise ImproperlyConfigured("DYNERR_MAX_REQUEST_MB must be at least DYNERR_MAX_UPLOAD_MB")
# A request from nobody signed in (the public verification page's PDF is at most 20 MB).
DYNERR_MAX_PUBLIC_REQUEST_MB = env.int("DYNERR_MAX_PUBLIC_REQUEST_MB", default=25)
if DYNERR_MAX_PUBLIC_REQUEST_MB <= 0:
    raise ImproperlyConfigured("DYNERR_MAX_PUBLIC_REQUEST_MB must be positive")
DATA_UPLOAD_MAX_MEMORY_SIZE = 5 * 1024 * 1024
FILE_UPLOAD_MAX_MEMORY_SIZE = 5 * 1024 * 1024
DATA_UPLOAD_MAX_NUMBER_FILES = 200

# Celery. The local default is a filesystem transport: a real worker process, no Redis.
CELERY_BROKER_URL = _with_redis_password(
    env.str("CELERY_BROKER_URL", default="memory://" if DYNERR_ENV == "test" else "filesystem://")
)
if "CELERY_BROKER_URL" in os.environ:
    # Celery reads this variable before its setting: it must carry the password too.
    os.environ["CELERY_BROKER_URL"] = CELERY_BROKER_URL
if CELERY_BROKER_URL.startswith("filesystem://"):
    _broker_dir = VAR_DIR / "broker"
    for _sub in ("out", "processed", "control"):
        (_broker_dir / _sub).mkdir(parents=True, exist_ok=True)
    CELERY_BROKER_TRANSPORT_OPTIONS = {
        "data_folder_in": str(_broker_dir / "out"),
        "data_folder_out": str(_broker_dir / "out"),
        "data_folder_processed": str(_broker_dir / "processed"),
        "control_folder": str(_broker_dir / "control"),
        "polling_interval": 0.2,
    }
CELERY_TASK_ALWAYS_EAGER = env.bool("CELERY_TASK_ALWAYS_EAGER", default=DYNERR_ENV == "test")
CELERY_TASK_EAGER_PROPAGATES = True
CELERY_TASK_ACKS_LATE = True
CELERY_TASK_REJECT_ON_WORKER_LOST = True
CELERY_WORKER_PREFETCH_MULTIPLIER = 1
CELERY_TASK_SERIALIZER = "json"
CELERY_ACCEPT_CONTENT = ["json"]
CELERY_TASK_IGNORE_RESULT = True
CELERY_TASK_TIME_LIMIT = env.int("CELERY_TASK_TIME_LIMIT", default=1800)
CELERY_TASK_SOFT_TIME_LIMIT = CELERY_TASK_TIME_LIMIT - 60
# Redis redelivers a message not acknowledged within visibility_timeout. With acks_late a
# message is acknowledged when its task ends, so the timeout must exceed the task's hard limit
# (else a long analysis is delivered twice while it runs); the quick recovery of work a dead
# worker held is the sweep's (below), not this timeout's.
if CELERY_BROKER_URL.startswith(("redis://", "rediss://")):
    CELERY_BROKER_TRANSPORT_OPTIONS = {"visibility_timeout": CELERY_TASK_TIME_LIMIT + 300}
# A broker that is down must not hold an upload's request for long: a failed send leaves the
# run queued for the sweep (core.jobs.send_task_on_commit).
CELERY_TASK_PUBLISH_RETRY_POLICY = {
    "max_retries": 2,
    "interval_start": 0,
    "interval_step": 0.5,
    "interval_max": 1,
}
CELERY_BROKER_CONNECTION_TIMEOUT = env.float("CELERY_BROKER_CONNECTION_TIMEOUT", default=3.0)
CELERY_BROKER_CONNECTION_RETRY_ON_STARTUP = True
# The worker writes a heartbeat on the object it analyses every DYNERR_HEARTBEAT_SECONDS; work
# "running" with no heartbeat for DYNERR_STALE_RUN_SECONDS has lost its worker and is re-queued.
DYNERR_HEARTBEAT_SECONDS = env.float("DYNERR_HEARTBEAT_SECONDS", default=10.0)
# Live run pages streamed as Server-Sent Events at once, per web process: each holds a web
# thread while it lasts; pages beyond it poll the state JSON (gunicorn's threads stay free).
DYNERR_LIVE_SSE_STREAMS = env.int("DYNERR_LIVE_SSE_STREAMS", default=2)
if DYNERR_LIVE_SSE_STREAMS < 0:
    raise ImproperlyConfigured("DYNERR_LIVE_SSE_STREAMS must be 0 or more")
DYNERR_STALE_RUN_SECONDS = env.int("DYNERR_STALE_RUN_SECONDS", default=60)
if DYNERR_HEARTBEAT_SECONDS > 0 and DYNERR_STALE_RUN_SECONDS < 3 * DYNERR_HEARTBEAT_SECONDS:
    raise ImproperlyConfigured("DYNERR_STALE_RUN_SECONDS must be at least three heartbeats")
# Work still "queued" this long (a message lost with a broker restart, or never sent) is sent
# again; re-sending is harmless, the analysis is idempotent.
DYNERR_QUEUED_RESEND_SECONDS = env.int("DYNERR_QUEUED_RESEND_SECONDS", default=120)
# The sweep runs every DYNERR_SWEEP_SECONDS from beat and, without beat, inside every worker
# (dynerr_web.celery.StaleWorkSweep), and once when a worker starts.
DYNERR_SWEEP_SECONDS = env.float("DYNERR_SWEEP_SECONDS", default=60.0)
CELERY_BEAT_SCHEDULE = {
    # The audit chain's head, signed, into AUDIT_HEAD_DIR once a day (core.audit).
    "publish-audit-head": {"task": "core.publish_audit_head", "schedule": 86400.0},
    # Changes the database triggers captured without an audit entry (bulk or raw SQL).
    "reconcile-audit-capture": {"task": "core.reconcile_audit_capture", "schedule": 60.0},
    "requeue-stale-runs": {"task": "core.requeue_stale_runs", "schedule": DYNERR_SWEEP_SECONDS},
}
# Where the signed daily audit heads are written: a folder outside the database (and
# preferably outside this host: mount write-once or replicated storage here).
AUDIT_HEAD_DIR = Path(env.str("AUDIT_HEAD_DIR", default=str(VAR_DIR / "audit-heads")))

REST_FRAMEWORK = {
    # Token first: an unauthenticated request gets 401 with "WWW-Authenticate: Token" (DRF
    # takes the header from the first class; SessionAuthentication has none, hence 403).
    "DEFAULT_AUTHENTICATION_CLASSES": [
        "rest_framework.authentication.TokenAuthentication",
        "rest_framework.authentication.SessionAuthentication",
    ],
    # Reverse proxies in front of the app whose X-Forwarded-For is trusted (1 behind the
    # compose Caddy); the client address of the lockout and the /verify/ throttle.
    "NUM_PROXIES": env.int("NUM_PROXIES", default=None),
    "DEFAULT_PERMISSION_CLASSES": ["dynerr_web.core.permissions.RolePermission"],
    "DEFAULT_SCHEMA_CLASS": "dynerr_web.core.schema.DynerrAutoSchema",
    # Error bodies name each message's stable code beside it (core/api.py).
    "EXCEPTION_HANDLER": "dynerr_web.core.api.exception_handler",
    "DEFAULT_PAGINATION_CLASS": "rest_framework.pagination.PageNumberPagination",
    "PAGE_SIZE": 50,
    "DEFAULT_THROTTLE_RATES": {"verify": "30/minute"},
}
SPECTACULAR_SETTINGS: dict[str, Any] = {
    "TITLE": "dynerr API",
    "DESCRIPTION": "Dynamic-mode error testing of marine navigation devices on motion benches.",
    "VERSION": "1",
    "SERVE_INCLUDE_SCHEMA": False,
    "SERVE_PERMISSIONS": ["rest_framework.permissions.IsAuthenticated"],
    # Swagger UI from our own static files: a lab network often has no route to a CDN.
    "SWAGGER_UI_DIST": "SIDECAR",
    "SWAGGER_UI_FAVICON_HREF": "SIDECAR",
    "REDOC_DIST": "SIDECAR",
}

# The laboratory named on certificates.
LAB_NAME = env.str("LAB_NAME", default="dynerr demonstration laboratory")
LAB_ADDRESS = env.str("LAB_ADDRESS", default="1 Metrology Quay, Saint Petersburg")
# ISO 3166-1 alpha-2 code of the laboratory's country, written into each certificate's DCC.
LAB_COUNTRY_CODE = env.str("LAB_COUNTRY_CODE", default="RU")
# PAdES signing key (PKCS#12). The demo makes a self-signed one under var/ when it is absent.
CERT_SIGNING_P12 = env.str("CERT_SIGNING_P12", default=str(VAR_DIR / "signing" / "lab.p12"))
CERT_SIGNING_P12_PASSWORD = _file_or_env(
    "CERT_SIGNING_P12_PASSWORD", default="" if PROD else "demo"
)

# RFC 3161 time-stamping authority: when set, signatures are PAdES B-T (B-LT when the
# revocation information of the chain can be collected); empty keeps them B-B.
CERT_TSA_URL = env.str("CERT_TSA_URL", default="")
CERT_TSA_USERNAME = env.str("CERT_TSA_USERNAME", default="")
CERT_TSA_PASSWORD = _file_or_env("CERT_TSA_PASSWORD", default="")
# PEM file of the roots the TSA's certificate chains to (empty: the system's trust store).
CERT_TSA_TRUST_ROOTS = env.str("CERT_TSA_TRUST_ROOTS", default="")
# Accreditation printed on certificates (empty: none printed); the mark is an image file.
LAB_ACCREDITATION_BODY = env.str("LAB_ACCREDITATION_BODY", default="")
LAB_ACCREDITATION_NUMBER = env.str("LAB_ACCREDITATION_NUMBER", default="")
LAB_ACCREDITATION_MARK = env.str("LAB_ACCREDITATION_MARK", default="")
# The default SITE_URL, which production refuses to print on an issued certificate's QR code.
SITE_URL_DEFAULT = "http://localhost:8000"

SESSION_COOKIE_HTTPONLY = True
# A session ends when the browser closes, and after DYNERR_SESSION_IDLE_SECONDS without a
# request (each request renews it: an idle timeout, not a fixed lifetime).
SESSION_EXPIRE_AT_BROWSER_CLOSE = True
SESSION_COOKIE_AGE = env.int("DYNERR_SESSION_IDLE_SECONDS", default=3600)
SESSION_SAVE_EVERY_REQUEST = True
if SESSION_COOKIE_AGE < 60:
    raise ImproperlyConfigured("DYNERR_SESSION_IDLE_SECONDS must be at least 60")
X_FRAME_OPTIONS = "DENY"
SECURE_CONTENT_TYPE_NOSNIFF = True
SECURE_REFERRER_POLICY = "same-origin"
if PROD:
    SECURE_SSL_REDIRECT = env.bool("SECURE_SSL_REDIRECT", default=True)
    SECURE_REDIRECT_EXEMPT = [r"^healthz$"]  # the container healthcheck speaks plain HTTP
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
    SECURE_HSTS_SECONDS = env.int("SECURE_HSTS_SECONDS", default=31536000)
    SECURE_HSTS_INCLUDE_SUBDOMAINS = True
    SECURE_HSTS_PRELOAD = True
    SESSION_COOKIE_SECURE = True
    CSRF_COOKIE_SECURE = True

LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "handlers": {"console": {"class": "logging.StreamHandler"}},
    "root": {"handlers": ["console"], "level": env.str("LOG_LEVEL", default="INFO")},
}

# Fault injection for the services tests only: a worker holds each bench-run analysis this
# many seconds after marking it running, so a test can kill it mid-analysis however fast the
# analysis itself is. Always 0 outside DYNERR_ENV=test.
DYNERR_TEST_ANALYSIS_DELAY_S = 0.0
if DYNERR_ENV == "test":
    DYNERR_TEST_ANALYSIS_DELAY_S = env.float("DYNERR_TEST_ANALYSIS_DELAY_S", default=0.0)
    PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]
    MEDIA_ROOT = Path(env.str("MEDIA_ROOT", default=str(VAR_DIR / "test-media")))

# ---- E-mail and calibration reminders (issue 12) -------------------------------------------
# EMAIL_URL (smtp://user:password@host:25, smtp+tls://…:587, consolemail://) or the EMAIL_HOST,
# EMAIL_PORT, EMAIL_HOST_USER, EMAIL_HOST_PASSWORD(_FILE), EMAIL_USE_TLS/SSL settings; without
# either, dev prints mail on the console and production sends through SMTP on localhost.
if _email_url := _file_or_env("EMAIL_URL"):
    try:
        globals().update(env.email_url_config(_email_url))
    except Exception as exc:
        raise ImproperlyConfigured(f"EMAIL_URL cannot be understood: {exc}") from exc
else:
    EMAIL_BACKEND = env.str(
        "EMAIL_BACKEND",
        default=(
            "django.core.mail.backends.smtp.EmailBackend"
            if PROD
            else "django.core.mail.backends.console.EmailBackend"
        ),
    )
    EMAIL_HOST = env.str("EMAIL_HOST", default="localhost")
    EMAIL_PORT = env.int("EMAIL_PORT", default=25)
    EMAIL_HOST_USER = env.str("EMAIL_HOST_USER", default="")
    EMAIL_HOST_PASSWORD = _file_or_env("EMAIL_HOST_PASSWORD")
    EMAIL_USE_TLS = env.bool("EMAIL_USE_TLS", default=False)
    EMAIL_USE_SSL = env.bool("EMAIL_USE_SSL", default=False)
DEFAULT_FROM_EMAIL = env.str("DEFAULT_FROM_EMAIL", default="dynerr <dynerr@localhost>")
EMAIL_TIMEOUT = env.int("EMAIL_TIMEOUT", default=30)


def _reminder_days(text: str) -> tuple[int, ...]:
    try:
        days = tuple(sorted({int(p) for p in text.split(",") if p.strip()}, reverse=True))
    except ValueError as exc:
        raise ImproperlyConfigured(
            f"DYNERR_REMINDER_DAYS must be whole days separated by commas, e.g. 30,7,1; "
            f"not {text!r}"
        ) from exc
    if not days or min(days) < 0:
        raise ImproperlyConfigured(f"DYNERR_REMINDER_DAYS needs days ≥ 0, not {text!r}")
    return days


# Calibration reminders go to the QA leads this many days before each due date (benches and
# reference standards), once per stage, from the daily beat task.
DYNERR_REMINDER_DAYS = _reminder_days(env.str("DYNERR_REMINDER_DAYS", default="30,7,1"))
CELERY_BEAT_SCHEDULE["calibration-reminders"] = {
    "task": "standards.send_calibration_reminders",
    "schedule": 86400.0,
}

# ---- Notifications (issue 12): webhooks ------------------------------------------------------
DYNERR_WEBHOOK_TIMEOUT_S = env.float("DYNERR_WEBHOOK_TIMEOUT_S", default=10.0)
# Attempts of one delivery before it is marked failed (backoff 30 s, 60 s, 120 s, … ≤ 1 h).
DYNERR_WEBHOOK_MAX_ATTEMPTS = env.int("DYNERR_WEBHOOK_MAX_ATTEMPTS", default=6)
# Webhook URLs must be https in production; dev and test also accept http (issue 19).
DYNERR_WEBHOOK_ALLOW_HTTP = not PROD
# A receiver checks X-Dynerr-Timestamp against its clock and refuses a delivery signed more
# than this many seconds ago or ahead (README, "Notifications"): a captured one cannot replay.
DYNERR_WEBHOOK_REPLAY_WINDOW_S = 300
# "127.0.0.1:PORT" entries a webhook may reach on loopback although every private, loopback,
# link-local, multicast or reserved address is refused: only the test suite's own receiver
# sets it (tests/web/insight/notifications/conftest.py). Production refuses to start with it set.
DYNERR_WEBHOOK_LOOPBACK_ALLOWED = env.list("DYNERR_WEBHOOK_LOOPBACK_ALLOWED", default=[])
if PROD and DYNERR_WEBHOOK_LOOPBACK_ALLOWED:
    raise ImproperlyConfigured(
        "DYNERR_WEBHOOK_LOOPBACK_ALLOWED is for the test suite's receiver only and must not "
        "be set when DYNERR_ENV=prod (webhooks never reach loopback in production)"
    )
SPECTACULAR_SETTINGS["ENUM_NAME_OVERRIDES"] = {
    **SPECTACULAR_SETTINGS.get("ENUM_NAME_OVERRIDES", {}),
    "WebhookEventEnum": "dynerr_web.insight.notifications.models.Event",
    "WebhookDeliveryStateEnum": "dynerr_web.insight.notifications.models.WebhookDelivery.State",
    # The certificate's states keep their name beside the delivery's (Certificate.State).
    "StateEnum": "dynerr_web.certification.models.Certificate.State",
    # A planned type test's status and a type-test record's verdict (testing.typetests).
    "TypeTestStatusEnum": "dynerr_web.testing.typetests.selectors.STATUSES",
    "TypeTestRecordVerdictEnum": "dynerr_web.testing.typetests.selectors.RECORD_VERDICTS",
    # A reference standard's kind beside a device type's (which keeps its former name).
    "KindEnum": "dynerr_web.registry.models.DeviceType.Kind",
    "ReferenceStandardKindEnum": "dynerr_web.lab.standards.models.ReferenceStandard.Kind",
}
