#!/usr/bin/env sh
# Make ./secrets/* for docker compose (never commit them: .gitignore, .dockerignore).
# Compose (without swarm) bind-mounts each secret file with its host owner and mode, and the
# app runs as uid 10001: the files are world-readable (644) inside a folder only the owner
# may enter (700), so no other host user reaches them and the containers can read them.
# The signing key is the laboratory's own PKCS#12: copy it to secrets/signing.p12 and its
# password to secrets/signing_p12_password (this script does not invent a signing identity).
set -eu
cd "$(dirname "$0")/.."
umask 077
mkdir -p secrets
rand() { python3 -c "import secrets; print(secrets.token_urlsafe($1))"; }
for name in secret_key:64 db_password:32 db_app_password:32 audit_hmac_key:48 \
    redis_password:32; do
  file="secrets/${name%%:*}"
  [ -s "$file" ] || rand "${name##*:}" > "$file"
done
for f in signing.p12 signing_p12_password; do
  [ -s "secrets/$f" ] || echo "secrets/$f is missing: put the laboratory's signing key there" >&2
done
chmod 700 secrets
chmod 644 secrets/* 2>/dev/null || true
ls -l secrets
