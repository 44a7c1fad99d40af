"""Send back to the queue the analyses a dead worker left ``running`` (also a beat task)."""

from __future__ import annotations

from django.conf import settings
from django.core.management.base import BaseCommand

from dynerr_web.core.jobs import requeue_stale_jobs


class Command(BaseCommand):
    help = "Re-queue the analyses (every registered job model) stuck in 'running'."

    def add_arguments(self, parser):
        parser.add_argument(
            "--older-than",
            type=float,
            default=None,
            metavar="SECONDS",
            help=f"running for longer than this (default DYNERR_STALE_RUN_SECONDS = "
            f"{settings.DYNERR_STALE_RUN_SECONDS})",
        )

    def handle(self, *args, older_than=None, **opts):
        n = requeue_stale_jobs(older_than_s=older_than)
        self.stdout.write(f"{n} analyses re-queued")
