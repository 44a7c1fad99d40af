# dynerr: one image for the web server (gunicorn), the Celery workers and beat.
# Build: docker build -t dynerr .   Run: see docker-compose.yml (settings from the environment).
FROM python:3.11-slim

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
COPY requirements.txt ./
RUN pip install -r requirements.txt

COPY . .
# Static files are collected at build time; the settings need a key of production length
# for that one command only (it signs nothing).
RUN SECRET_KEY=build-only-key-000000000000000000000000000000000000000000000 \
    AUDIT_HMAC_KEY=build-only-audit-key-0000000000000000 \
    ALLOWED_HOSTS=localhost python manage.py collectstatic --noinput -v0

RUN useradd --system --uid 10001 --home-dir /var/lib/dynerr --create-home dynerr \
 && mkdir -p /var/lib/dynerr/media \
 && chown -R dynerr:dynerr /var/lib/dynerr
USER dynerr
VOLUME ["/var/lib/dynerr"]
EXPOSE 8000

# The web process; workers and beat override the command (docker-compose.yml).
CMD ["gunicorn", "dynerr_web.wsgi:application", "--bind", "0.0.0.0:8000", \
     "--workers", "3", "--timeout", "120", "--access-logfile", "-"]
