# dynerr in production shape: a TLS reverse proxy (Caddy), web (gunicorn), two Celery workers,
# beat, PostgreSQL, Redis; a one-shot "migrate" the others wait for. One image, built once.
#   cp .env.example .env             # ALLOWED_HOSTS, DYNERR_DOMAIN, the image digests…
#   deploy/make_secrets.sh           # ./secrets/*: keys and passwords, mode 600 (never commit)
#   docker compose build && docker compose up -d
#   docker compose run --rm migrate python manage.py createsuperuser
# More workers: docker compose up -d --scale worker=4 (they share the broker and database).
#
# Secrets are files under /run/secrets (never in .env, never in the image): the Django key,
# the owner's and the runtime role's database passwords, the PAdES signing key and its
# password, the audit chain's HMAC key, Redis's password. Every image is pinned by a digest a
# person reviewed (PYTHON_IMAGE, POSTGRES_IMAGE, REDIS_IMAGE, CADDY_IMAGE in .env): a tag alone
# may name other bytes tomorrow; deploy/check_compose.py refuses a tag-only image. The application connects as the restricted role "dynerr_app" (SELECT, INSERT,
# UPDATE, DELETE only: no TRUNCATE, no DDL); only "migrate" connects as the owner.

x-app: &app
  image: dynerr:${DYNERR_TAG:-latest}
  # Built once by the "migrate" service; never pulled from a registry.
  pull_policy: never
  env_file: .env
  environment: &app-env
    DYNERR_ENV: prod
    DATABASE_URL: postgres://dynerr_app@db:5432/${POSTGRES_DB:-dynerr}
    DATABASE_PASSWORD_FILE: /run/secrets/db_app_password
    SECRET_KEY_FILE: /run/secrets/secret_key
    CERT_SIGNING_P12: /run/secrets/signing_p12
    CERT_SIGNING_P12_PASSWORD_FILE: /run/secrets/signing_p12_password
    # The audit chain's HMAC key (read through AUDIT_HMAC_KEY_FILE): outside the database.
    AUDIT_HMAC_KEY_FILE: /run/secrets/audit_hmac_key
    # Broker and cache on databases of their own (0 and 1); the password is added to both
    # from REDIS_PASSWORD_FILE (settings.py), never written in a URL here.
    CELERY_BROKER_URL: redis://redis:6379/0
    CACHE_URL: redis://redis:6379/1
    REDIS_PASSWORD_FILE: /run/secrets/redis_password
    MEDIA_ROOT: /var/lib/dynerr/media
    # Behind exactly one proxy (Caddy): its X-Forwarded-For names the client.
    NUM_PROXIES: "1"
  secrets: [secret_key, db_app_password, signing_p12, signing_p12_password, audit_hmac_key,
            redis_password]
  volumes:
    # Raw logs and certificates. Workers on other hosts need the same files: mount shared
    # storage here, or set AWS_STORAGE_BUCKET_NAME (S3-compatible) in .env instead.
    - media:/var/lib/dynerr
  depends_on: &app-deps
    db:
      condition: service_healthy
    redis:
      condition: service_healthy
    migrate:
      condition: service_completed_successfully
  restart: unless-stopped

services:
  migrate:
    <<: *app
    # The only service with build: the image is built once and shared (image: above).
    build:
      context: .
      args:
        PYTHON_IMAGE: ${PYTHON_IMAGE:?set PYTHON_IMAGE=python:3.11-slim@sha256:<digest> in .env}
    environment:
      <<: *app-env
      # The owner runs the migrations and (re)grants the runtime role.
      DATABASE_URL: postgres://${POSTGRES_USER:-dynerr}@db:5432/${POSTGRES_DB:-dynerr}
      DATABASE_PASSWORD_FILE: /run/secrets/db_password
    secrets: [secret_key, db_password, db_app_password, signing_p12, signing_p12_password,
              audit_hmac_key, redis_password]
    command: >-
      sh -c "python manage.py migrate --noinput &&
             python manage.py db_runtime_role --role dynerr_app
             --password-file /run/secrets/db_app_password"
    depends_on:
      db:
        condition: service_healthy
    restart: "no"

  web:
    <<: *app
    command: gunicorn -c deploy/gunicorn.conf.py dynerr_web.wsgi:application
    # Not published: only the proxy reaches it on the compose network.
    expose:
      - "8000"
    healthcheck:
      # /healthz is answered before the host check and the HTTPS redirect.
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=5)"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 20s

  worker:
    <<: *app
    command: celery -A dynerr_web worker --loglevel=INFO --concurrency=2 --hostname=worker@%h
    deploy:
      replicas: 2
    healthcheck:
      test: ["CMD-SHELL", "celery -A dynerr_web inspect ping --destination worker@$$HOSTNAME --timeout 10 | grep -q pong"]
      interval: 60s
      timeout: 30s
      retries: 3
      start_period: 60s

  listener:
    <<: *app
    # Live bench runs: NMEA 0183 over UDP (IEC 61162-450 datagrams) and TCP into the runs'
    # journals (manage.py bench_listen); only the database is written, so the web and the
    # workers restart without it losing a line. Published on the bench network's ports.
    command: python manage.py bench_listen --host 0.0.0.0 --udp 10110 --tcp 10111
    ports:
      - "10110:10110/udp"
      - "10111:10111/tcp"
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 10111), 5).close()"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 20s

  beat:
    <<: *app
    # Re-queues analyses a dead worker left "running" (benchruns.requeue_stale_runs).
    command: celery -A dynerr_web beat --loglevel=INFO --schedule=/var/lib/dynerr/celerybeat-schedule
    healthcheck:
      # Beat rewrites its schedule file at least every few minutes while it ticks.
      test: ["CMD", "python", "deploy/beat_healthcheck.py", "/var/lib/dynerr/celerybeat-schedule", "900"]
      interval: 60s
      timeout: 10s
      retries: 3
      start_period: 120s

  proxy:
    image: ${CADDY_IMAGE:?set CADDY_IMAGE=caddy:2@sha256:<digest> in .env}
    ports:
      - "80:80"
      - "443:443"
    environment:
      DYNERR_DOMAIN: ${DYNERR_DOMAIN:?set DYNERR_DOMAIN (the public host name) in .env}
      DYNERR_TLS: ${DYNERR_TLS:-internal}
    volumes:
      - ./deploy/Caddyfile:/etc/caddy/Caddyfile:ro
      - caddydata:/data
      - caddyconfig:/config
    depends_on:
      web:
        condition: service_healthy
    restart: unless-stopped

  db:
    image: ${POSTGRES_IMAGE:?set POSTGRES_IMAGE=postgres:16@sha256:<digest> in .env}
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-dynerr}
      POSTGRES_PASSWORD_FILE: /run/secrets/db_password
      POSTGRES_DB: ${POSTGRES_DB:-dynerr}
    secrets: [db_password]
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER} -d $${POSTGRES_DB}"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  redis:
    image: ${REDIS_IMAGE:?set REDIS_IMAGE=redis:7@sha256:<digest> in .env}
    # The password from the compose secret, given on stdin as configuration (never on the
    # command line, where `ps` would show it).
    command: >-
      sh -c 'printf "requirepass %s\n" "$$(cat /run/secrets/redis_password)"
      | exec redis-server - --appendonly yes'
    secrets: [redis_password]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD-SHELL", "REDISCLI_AUTH=\"$$(cat /run/secrets/redis_password)\" redis-cli ping | grep -q PONG"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

secrets:
  secret_key:
    file: ./secrets/secret_key
  db_password:
    file: ./secrets/db_password
  db_app_password:
    file: ./secrets/db_app_password
  signing_p12:
    file: ./secrets/signing.p12
  signing_p12_password:
    file: ./secrets/signing_p12_password
  audit_hmac_key:
    file: ./secrets/audit_hmac_key
  redis_password:
    file: ./secrets/redis_password

volumes:
  media:
  pgdata:
  redisdata:
  caddydata:
  caddyconfig:
