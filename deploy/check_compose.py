"""Check docker-compose.yml, the Dockerfile and the lock file without a Docker engine.

``docker compose config -q`` checks the syntax where a compose client exists; this checks
what the production stack relies on (CI runs it: .ci/run). Exit 0, or 1 with each problem.

    python deploy/check_compose.py [project folder]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml
from packaging.requirements import Requirement

APP_SERVICES = ("migrate", "web", "worker", "beat", "listener")
SECRETS = {
    "SECRET_KEY_FILE": "secret_key",
    "DATABASE_PASSWORD_FILE": "db_app_password",
    "CERT_SIGNING_P12": "signing_p12",
    "CERT_SIGNING_P12_PASSWORD_FILE": "signing_p12_password",
    "AUDIT_HMAC_KEY_FILE": "audit_hmac_key",
    "REDIS_PASSWORD_FILE": "redis_password",
}
# The images pulled from a registry: each named by a variable .env fills with a digest a
# person reviewed (as PYTHON_IMAGE is for the build), or written with its @sha256: here.
PULLED_IMAGES = {"db": "POSTGRES_IMAGE", "redis": "REDIS_IMAGE", "proxy": "CADDY_IMAGE"}
IMAGE_NAMES = {"db": "postgres", "redis": "redis", "proxy": "caddy"}
DIGEST = re.compile(
    r"^[a-z0-9./_-]+(:[\w.-]+)?@sha256:(?:[0-9a-f]{64}|FILL-IN-THE-DIGEST-YOU-REVIEWED)$"
)
PLAIN_SECRETS = (
    "SECRET_KEY",
    "POSTGRES_PASSWORD",
    "DATABASE_PASSWORD",
    "AUDIT_HMAC_KEY",
    "REDIS_PASSWORD",
    "CERT_SIGNING_P12_PASSWORD",
    "AWS_SECRET_ACCESS_KEY",
)


def _lock(text: str) -> dict[str, tuple[str, list[str]]]:
    out, joined = {}, text.replace("\\\n", " ")
    for line in joined.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        m = re.match(r"^([A-Za-z0-9_.\-\[\],]+)==(\S+)\s*(.*)$", line)
        if not m:
            out[line] = ("", [])
            continue
        name = re.sub(r"\[.*\]", "", m.group(1)).lower().replace("_", "-")
        out[name] = (m.group(2), re.findall(r"--hash=sha256:([0-9a-f]{64})", m.group(3)))
    return out


def problems(root: Path) -> list[str]:
    compose = yaml.safe_load((root / "docker-compose.yml").read_text())
    services = compose.get("services", {})
    bad = [
        f"service {name} is missing"
        for name in (*APP_SERVICES, "proxy", "db", "redis")
        if name not in services
    ]
    if bad:
        return bad
    for check in (_image_problems, _migrate_problems, _runtime_problems):
        bad += check(services)
    bad += _secret_problems(compose)
    bad += _pinned_image_problems(root, services)
    bad += _redis_problems(services)
    bad += _healthcheck_problems(services)
    bad += _proxy_problems(root, services)
    bad += _dockerfile_problems(root)
    bad += _lock_problems(root)
    return bad


def _image_problems(services: dict) -> list[str]:
    """One image, built once by migrate; the long-running services wait for it."""
    bad: list[str] = []
    built = [n for n, s in services.items() if "build" in s]
    if built != ["migrate"]:
        bad.append(f"exactly one service builds the image (migrate), not {built}")
    images = {services[n].get("image") for n in APP_SERVICES}
    if len(images) != 1 or None in images:
        bad.append(f"the app services must share one image, not {images}")
    for n in ("web", "worker", "beat", "listener"):
        s = services[n]
        if s.get("pull_policy") != "never":
            bad.append(f"{n}: pull_policy must be never (the image is built here, once)")
        dep = (s.get("depends_on") or {}).get("migrate", {})
        if dep.get("condition") != "service_completed_successfully":
            bad.append(f"{n} must wait for migrate (service_completed_successfully)")
        if "healthcheck" not in s:
            bad.append(f"{n} has no healthcheck")
    return bad


def _migrate_problems(services: dict) -> list[str]:
    """The one-shot migrate service."""
    bad: list[str] = []
    mig = services["migrate"]
    cmd = mig.get("command", "")
    if "migrate" not in cmd or "db_runtime_role" not in cmd:
        bad.append("migrate must run manage.py migrate and db_runtime_role")
    if str(mig.get("restart", "no")) != "no":
        bad.append("migrate is one-shot: restart: 'no'")
    if "PYTHON_IMAGE" not in str(mig.get("build", {}).get("args", {})):
        bad.append("migrate's build must pass PYTHON_IMAGE (the pinned base)")
    return bad


def _runtime_problems(services: dict) -> list[str]:
    """web, worker and beat: the runtime role, a shared cache, secrets as files."""
    bad: list[str] = []
    owner_url = services["migrate"]["environment"]["DATABASE_URL"]
    for n in ("web", "worker", "beat"):
        env = services[n].get("environment", {})
        url = env.get("DATABASE_URL", "")
        if not url.startswith("postgres://dynerr_app@"):
            bad.append(f"{n} must connect as the runtime role dynerr_app, not {url!r}")
        if url == owner_url:
            bad.append(f"{n} connects as the owner")
        if env.get("CACHE_URL", "").split(":")[0] != "redis":
            bad.append(f"{n}: CACHE_URL must be a shared Redis")
        for var, secret in SECRETS.items():
            if env.get(var) != f"/run/secrets/{secret}":
                bad.append(f"{n}: {var} must be /run/secrets/{secret}")
            if secret not in (services[n].get("secrets") or []):
                bad.append(f"{n}: secret {secret} is not mounted")
    for n, s in services.items():
        env = s.get("environment") or {}
        bad += [
            f"{n}: {var} in the environment (use a *_FILE secret)"
            for var in PLAIN_SECRETS
            if var in env
        ]
    return bad


def _secret_problems(compose: dict) -> list[str]:
    """Every secret declared as a file; the database's password read from one."""
    bad = [
        f"secret {secret} is not declared as a file"
        for secret in (
            "secret_key",
            "db_password",
            "db_app_password",
            "signing_p12",
            "signing_p12_password",
            "audit_hmac_key",
            "redis_password",
        )
        if "file" not in (compose.get("secrets") or {}).get(secret, {})
    ]
    db_env = compose["services"]["db"].get("environment", {})
    if db_env.get("POSTGRES_PASSWORD_FILE") != "/run/secrets/db_password":
        bad.append("db: POSTGRES_PASSWORD_FILE must be /run/secrets/db_password")
    return bad


def _env_example(root: Path) -> dict[str, str]:
    out = {}
    for line in (root / ".env.example").read_text().splitlines():
        if re.match(r"^[A-Z_][A-Z0-9_]*=", line):
            key, _, value = line.partition("=")
            out[key] = value.strip()
    return out


def _pinned_image_problems(root: Path, services: dict) -> list[str]:
    """postgres, redis and caddy pinned by digest: a tag alone may name other bytes tomorrow."""
    bad: list[str] = []
    example = _env_example(root)
    for name, var in PULLED_IMAGES.items():
        image = str(services[name].get("image", ""))
        m = re.fullmatch(r"\$\{(\w+):\?[^}]*\}", image)
        if m:
            if m.group(1) != var:
                bad.append(f"{name}: image must be ${{{var}:?…}}, not {image!r}")
                continue
            shown = example.get(var, "")
            if not DIGEST.match(shown) or not shown.startswith(IMAGE_NAMES[name]):
                bad.append(f".env.example must show {var}={IMAGE_NAMES[name]}:<tag>@sha256:…")
        elif not DIGEST.match(image) or "FILL-IN" in image:
            bad.append(f"{name}: image {image!r} is not pinned by digest (name:tag@sha256:…)")
        elif not image.startswith(IMAGE_NAMES[name]):
            bad.append(f"{name} must run {IMAGE_NAMES[name]}, not {image!r}")
    return bad


def _redis_problems(services: dict) -> list[str]:
    """Redis asks for a password (a compose secret); broker and cache on databases of their own."""
    bad: list[str] = []
    redis = services["redis"]
    command = str(redis.get("command", ""))
    if "requirepass" not in command or "/run/secrets/redis_password" not in command:
        bad.append("redis must requirepass the password of /run/secrets/redis_password")
    if "redis_password" not in (redis.get("secrets") or []):
        bad.append("redis: secret redis_password is not mounted")
    hc = " ".join(map(str, redis.get("healthcheck", {}).get("test", [])))
    if "REDISCLI_AUTH" not in hc:
        bad.append("redis's healthcheck must authenticate (REDISCLI_AUTH)")
    for n in APP_SERVICES:
        env = services[n].get("environment") or {}
        broker, cache = env.get("CELERY_BROKER_URL", ""), env.get("CACHE_URL", "")
        if "@" in broker or "@" in cache:
            bad.append(f"{n}: no password in a Redis URL (REDIS_PASSWORD_FILE adds it)")
        if broker.startswith("redis://") and broker.rsplit("/", 1)[-1] == cache.rsplit("/", 1)[-1]:
            bad.append(f"{n}: the cache must be on a Redis database of its own, not the broker's")
    return bad


def _healthcheck_problems(services: dict) -> list[str]:
    bad: list[str] = []
    hc = " ".join(map(str, services["web"]["healthcheck"]["test"]))
    if "127.0.0.1:8000/healthz" not in hc:
        bad.append("web's healthcheck must GET http://127.0.0.1:8000/healthz")
    if "inspect ping" not in " ".join(map(str, services["worker"]["healthcheck"]["test"])):
        bad.append("worker's healthcheck must be celery inspect ping")
    if "beat_healthcheck.py" not in " ".join(map(str, services["beat"]["healthcheck"]["test"])):
        bad.append("beat's healthcheck must check the schedule file's age")
    if "gunicorn.conf.py" not in services["web"].get("command", ""):
        bad.append("web must run gunicorn -c deploy/gunicorn.conf.py")
    return bad


def _proxy_problems(root: Path, services: dict) -> list[str]:
    """Caddy in front, the only published port; gunicorn's threaded workers behind it."""
    bad: list[str] = []
    proxy = services["proxy"]
    if "443:443" not in [str(p) for p in proxy.get("ports", [])]:
        bad.append("proxy must publish 443")
    # the listener takes the bench network's NMEA (UDP/TCP, not HTTP): its two ports only
    if any("ports" in services[n] for n in APP_SERVICES if n != "listener"):
        bad.append("only the proxy publishes ports")
    listener_ports = {str(p) for p in services["listener"].get("ports", [])}
    if listener_ports - {"10110:10110/udp", "10111:10111/tcp"}:
        bad.append(f"the listener publishes only its NMEA ports, not {sorted(listener_ports)}")
    caddy = (root / "deploy" / "Caddyfile").read_text()
    if "reverse_proxy web:8000" not in caddy:
        bad.append("Caddyfile must reverse_proxy web:8000")
    gconf = (root / "deploy" / "gunicorn.conf.py").read_text()
    if 'worker_class = "gthread"' not in gconf:
        bad.append("gunicorn must use gthread workers (long uploads)")
    return bad


def _dockerfile_problems(root: Path) -> list[str]:
    """A pinned base image, no secret in the example environment, hashed installs."""
    bad: list[str] = []
    docker = (root / "Dockerfile").read_text()
    froms = re.findall(r"^FROM\s+(\S+)", docker, re.M)
    if froms != ["${PYTHON_IMAGE}"] or not re.search(r"^ARG PYTHON_IMAGE\s*$", docker, re.M):
        bad.append(f"the Dockerfile's base must be ARG PYTHON_IMAGE without default: {froms}")
    example = (root / ".env.example").read_text()
    if not re.search(r"^PYTHON_IMAGE=python:3\.11-slim@sha256:", example, re.M):
        bad.append(".env.example must show PYTHON_IMAGE pinned by @sha256:")
    bad += [
        f".env.example must not carry {var} (a secret)"
        for var in PLAIN_SECRETS
        if re.search(rf"^{var}=", example, re.M)
    ]
    if "--require-hashes -r requirements.lock" not in docker:
        bad.append("the Dockerfile must pip install --require-hashes -r requirements.lock")
    return bad


def _lock_problems(root: Path) -> list[str]:
    """Every locked package pinned and hashed; every requirement locked within its range."""
    lock = _lock((root / "requirements.lock").read_text())
    bad = [
        f"requirements.lock: {name} lacks ==version or --hash"
        for name, (version, hashes) in lock.items()
        if not version or not hashes
    ]
    for line in (root / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if not line:
            continue
        req = Requirement(line)
        key = req.name.lower().replace("_", "-")
        if key not in lock:
            bad.append(f"requirements.lock lacks {req.name} (regenerate it)")
        elif not req.specifier.contains(lock[key][0], prereleases=True):
            bad.append(f"requirements.lock has {req.name}=={lock[key][0]}, outside {req.specifier}")
    return bad


def main(argv: list[str]) -> int:
    root = Path(argv[1] if len(argv) > 1 else Path(__file__).resolve().parents[1])
    bad = problems(root)
    for p in bad:
        print(f"docker-compose check: {p}", file=sys.stderr)
    if not bad:
        print("docker-compose.yml, Dockerfile and requirements.lock hold together")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
