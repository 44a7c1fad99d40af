"""Make the lab's self-signed demo signing key (PKCS#12) at settings.CERT_SIGNING_P12."""

from django.conf import settings
from django.core.management.base import BaseCommand

from dynerr_web.certification.signing import ensure_signing_key, lab_certificate_sha256


class Command(BaseCommand):
    help = (
        "Write a self-signed RSA-2048 signing key and certificate to CERT_SIGNING_P12 "
        "(password CERT_SIGNING_P12_PASSWORD) if the file does not exist. A real lab "
        "replaces it with a key its CA issued."
    )

    def add_arguments(self, parser):
        parser.add_argument(
            "--force",
            action="store_true",
            help="Replace an existing key (certificates signed with the old "
            "one will no longer verify).",
        )
        parser.add_argument("--common-name", default="", help="Subject CN (default LAB_NAME).")
        parser.add_argument("--days", type=int, default=3650, help="Validity in days.")

    def handle(self, *args, force=False, common_name="", days=3650, **opts):
        made = ensure_signing_key(force=force, common_name=common_name or None, valid_days=days)
        path = settings.CERT_SIGNING_P12
        if made:
            self.stdout.write(self.style.SUCCESS(f"wrote a self-signed signing key to {path}"))
        else:
            self.stdout.write(f"{path} exists; kept it (use --force to replace it)")
        self.stdout.write(f"certificate SHA-256 fingerprint: {lab_certificate_sha256()}")
