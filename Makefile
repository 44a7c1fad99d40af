# dynerr — two commands on a fresh machine:
#   make run    virtual environment, install, migrate SQLite under var/, demo data, serve with a
#               real local Celery worker (filesystem broker, no Redis) on http://127.0.0.1:8000
#   make test   virtual environment, install the dev requirements, run the tests
# Other targets: make test-fast (no browser, services or slow tests), make lint, make check,
# make demo, make clean.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
ADDR ?= 127.0.0.1:8000
# Certificate QR codes and verify links name the address `make run` serves on (ADDR), unless
# SITE_URL is given (e.g. the host name others reach behind ADDR=0.0.0.0:8000).
SITE_URL ?= http://$(ADDR)
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: run test test-fast lint check demo migrate clean venv venv-dev

$(PY):
	$(PYTHON) -m venv $(VENV)

# Stamps so a second `make` does not reinstall; they follow the requirement files.
$(VENV)/.installed-run: requirements.txt | $(PY)
	$(PIP) install -q -r requirements.txt
	touch $@

$(VENV)/.installed-dev: requirements.txt requirements-dev.txt | $(PY)
	$(PIP) install -q -r requirements-dev.txt
	touch $@ $(VENV)/.installed-run

venv: $(VENV)/.installed-run
venv-dev: $(VENV)/.installed-dev

migrate: venv
	DYNERR_ENV=dev $(PY) manage.py migrate --noinput -v0

demo: migrate
	DYNERR_ENV=dev SITE_URL=$(SITE_URL) $(PY) manage.py demo_data

run: demo
	DYNERR_ENV=dev $(PY) manage.py collectstatic --noinput -v0
	DYNERR_ENV=dev SITE_URL=$(SITE_URL) $(PY) manage.py runlocal $(ADDR)

# Test workers (pytest-xdist; `auto`: one per CPU). The tests that start services of their own
# (tests/services, tests/browser) run one after another on one worker (tests/conftest.py).
TEST_WORKERS ?= auto

test: venv-dev
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadgroup

# Feedback in minutes: no browser, no services, no slow checks; the test database is kept
# between runs (--reuse-db; `--create-db` after a new migration).
test-fast: venv-dev
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadgroup --reuse-db -m "not browser and not services and not slow"

lint: venv-dev
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports

check: venv-dev
	DYNERR_ENV=dev $(PY) manage.py check
	DYNERR_ENV=dev $(PY) manage.py makemigrations --check --dry-run

clean:
	rm -rf var/dynerr.sqlite3 var/media var/broker var/staticfiles var/test-media \
	       var/celerybeat-schedule* .pytest_cache .ruff_cache .mypy_cache
