"""gunicorn settings of the web container (``gunicorn -c deploy/gunicorn.conf.py``).

Threaded workers (gthread): a request that parses a 40 MB upload occupies one thread, not a
whole worker, and the worker's heartbeat is kept by its main loop, so the arbiter does not
kill a worker in the middle of a long upload; the analysis itself runs in Celery workers.
Everything can be overridden with GUNICORN_* variables (GUNICORN_CMD_ARGS too).
"""

import os

bind = os.environ.get("GUNICORN_BIND", "0.0.0.0:8000")
workers = int(os.environ.get("GUNICORN_WORKERS", "3"))
worker_class = "gthread"
threads = int(os.environ.get("GUNICORN_THREADS", "4"))
# A request (an upload through a slow link, validated by the reader) may take this long.
timeout = int(os.environ.get("GUNICORN_TIMEOUT", "300"))
graceful_timeout = 30
keepalive = 5
# Recycle workers now and then (a long-lived process's memory after big numpy arrays).
max_requests = int(os.environ.get("GUNICORN_MAX_REQUESTS", "1000"))
max_requests_jitter = 100
accesslog = "-"
errorlog = "-"
# Only the reverse proxy talks to gunicorn; trust its X-Forwarded-* (compose network).
forwarded_allow_ips = os.environ.get("GUNICORN_FORWARDED_ALLOW_IPS", "*")
