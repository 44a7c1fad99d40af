"""Export the audit trail (or a filtered part) as CSV or JSON, oldest first, with hashes."""

from django.core.management.base import BaseCommand

from dynerr_web.certification.selectors import audit_entry_list
from dynerr_web.core.audit import audit_record, export_csv, export_json
from dynerr_web.core.models import AuditEntry


class Command(BaseCommand):
    help = (
        "Write the audit trail as CSV or JSON. A JSON export of the whole trail can be "
        "checked later without the database: manage.py verify_audit_chain --file F."
    )

    def add_arguments(self, parser):
        parser.add_argument("--format", choices=("csv", "json"), default="json")
        parser.add_argument("--output", "-o", default="-", help="File (default: stdout).")
        parser.add_argument("--model", default="", help="app_label.modelname")
        parser.add_argument("--object-pk", default="")
        parser.add_argument("--actor", default="", help="username")
        parser.add_argument("--since", default="", help="YYYY-MM-DD")
        parser.add_argument("--until", default="", help="YYYY-MM-DD")

    def handle(self, *args, **o):
        filters = {k: o[k] for k in ("model", "actor", "since", "until") if o[k]}
        if o["object_pk"]:
            filters["object_pk"] = o["object_pk"]
        qs = audit_entry_list(filters={**filters, "order": "asc"}).iterator(chunk_size=2000)
        chunks = export_json(qs, filters=filters) if o["format"] == "json" else export_csv(qs)
        if o["output"] == "-":
            for chunk in chunks:
                self.stdout.write(chunk, ending="")
        else:
            with open(o["output"], "w", encoding="utf-8", newline="") as fh:
                for chunk in chunks:
                    fh.write(chunk)
        audit_record(
            action=AuditEntry.Action.EVENT,
            model="core.auditentry",
            object_pk="*",
            object_repr="audit trail export",
            changes={
                "event": "export",
                "format": o["format"],
                "via": "command",
                "filters": filters,
            },
        )
