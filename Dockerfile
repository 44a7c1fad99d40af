# dynerr: one image for the web server (gunicorn), the Celery workers, beat and the one-shot
# migrate step. Built once by docker compose (service "migrate"); see docker-compose.yml.
#
# The base is pinned by digest: set PYTHON_IMAGE=python:3.11-slim@sha256:<digest> (in .env for
# compose, or --build-arg). Get the digest of the tag you reviewed with
#   docker buildx imagetools inspect python:3.11-slim --format '{{json .Manifest.Digest}}'
# There is deliberately no default: an unpinned base would make the image unreproducible.
ARG PYTHON_IMAGE
FROM ${PYTHON_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    DYNERR_ENV=prod \
    DYNERR_VAR_DIR=/var/lib/dynerr \
    STATIC_ROOT=/app/staticfiles

# DejaVu fonts typeset the certificates (Cyrillic); psycopg[binary] brings its own libpq.
RUN apt-get update \
 && apt-get install -y --no-install-recommends fonts-dejavu-core \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# Every package at the version the tests ran on, each checked against its SHA-256; nothing
# that is not in the lock is installed (--no-deps).
COPY requirements.lock ./
RUN pip install --no-deps --require-hashes -r requirements.lock

COPY . .
# Static files are collected at build time; the settings need a key of production length
# and a shared cache URL for that one command only (it signs and caches nothing).
RUN SECRET_KEY=build-only-key-000000000000000000000000000000000000000000000 \
    AUDIT_HMAC_KEY=build-only-audit-key-0000000000000000 \
    CACHE_URL=redis://build-only:6379/0 \
    ALLOWED_HOSTS=localhost python manage.py collectstatic --noinput -v0

RUN useradd --system --uid 10001 --home-dir /var/lib/dynerr --create-home dynerr \
 && mkdir -p /var/lib/dynerr/media \
 && chown -R dynerr:dynerr /var/lib/dynerr
USER dynerr
VOLUME ["/var/lib/dynerr"]
EXPOSE 8000

# The web process; migrate, workers and beat override the command (docker-compose.yml).
CMD ["gunicorn", "-c", "deploy/gunicorn.conf.py", "dynerr_web.wsgi:application"]
