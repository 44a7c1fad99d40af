#!/usr/bin/env sh
# Make ./secrets/* for docker compose (files, mode 600; never commit them: .gitignore).
# The signing key is the laboratory's own PKCS#12: copy it to secrets/signing.p12 and its
# password to secrets/signing_p12_password (this script does not invent a signing identity).
set -eu
cd "$(dirname "$0")/.."
umask 077
mkdir -p secrets
rand() { python3 -c "import secrets; print(secrets.token_urlsafe($1))"; }
for name in secret_key:64 db_password:32 db_app_password:32; do
  file="secrets/${name%%:*}"
  [ -s "$file" ] || rand "${name##*:}" > "$file"
done
for f in signing.p12 signing_p12_password; do
  [ -s "secrets/$f" ] || echo "secrets/$f is missing: put the laboratory's signing key there" >&2
done
ls -l secrets
