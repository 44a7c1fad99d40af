"""``manage.py bench_listen --udp PORT --tcp PORT``: the listener of live bench runs.

NMEA 0183 sentences over UDP (IEC 61162-450-style datagrams) and TCP become the journals of
the recording live runs whose source they name (:mod:`dynerr_web.testing.benchruns.live.
listener`). It writes only the journal (the database), so the web and the workers restart
without it losing a line; ``make run`` (``runlocal``) and the compose stack start it.
"""

from __future__ import annotations

import signal

from django.core.management.base import BaseCommand, CommandError

from dynerr_web.testing.benchruns.live.listener import FLUSH_S, Listener


class Command(BaseCommand):
    help = "Receive live bench runs over UDP (IEC 61162-450) and TCP into their journals."

    def add_arguments(self, parser):
        parser.add_argument("--host", default="127.0.0.1", help="address to bind")
        parser.add_argument("--udp", type=int, default=None, help="UDP port (61162-450)")
        parser.add_argument("--tcp", type=int, default=None, help="TCP port (lines)")
        parser.add_argument("--source", default="", help="source of TCP lines without a tag block")
        parser.add_argument("--flush", type=float, default=FLUSH_S, help="seconds per chunk")

    def handle(self, *args, host, udp, tcp, source, flush, **opts):
        if udp is None and tcp is None:
            raise CommandError("give --udp PORT and/or --tcp PORT")
        listener = Listener(host=host, udp_port=udp, tcp_port=tcp, default_source=source)

        def _stop(signum, frame):
            listener.shutdown()

        signal.signal(signal.SIGTERM, _stop)
        signal.signal(signal.SIGINT, _stop)
        self.stdout.write(
            f"bench_listen: udp {listener.udp_address} tcp {listener.tcp_address}; Ctrl-C stops"
        )
        listener.serve_forever(flush_s=flush)
        self.stdout.write(f"bench_listen stopped: {listener.counts.to_dict()}")
