"""The lab's roles. Each is a Django group; a user may hold several.

What each may do is declared next to the views (``read_roles`` / ``write_roles``) and checked
by :class:`dynerr_web.core.permissions.RolePermission` and :class:`RoleRequiredMixin`.
"""

from __future__ import annotations

from django.utils.translation import gettext_lazy as _

QA_OPERATOR = "qa_operator"
QA_LEAD = "qa_lead"
MANAGER = "manager"
AUDITOR = "auditor"
ADMIN = "admin"

ALL_ROLES: tuple[str, ...] = (QA_OPERATOR, QA_LEAD, MANAGER, AUDITOR, ADMIN)
LABELS = {
    QA_OPERATOR: _("QA operator"),
    QA_LEAD: _("QA lead"),
    MANAGER: _("Manager"),
    AUDITOR: _("Auditor"),
    ADMIN: _("Administrator"),
}

# Common role sets, so views name intent instead of repeating tuples.
EVERYONE = ALL_ROLES
QA = (QA_OPERATOR, QA_LEAD, ADMIN)
LEADS = (QA_LEAD, ADMIN)
ADMINS = (ADMIN,)
MANAGEMENT = (MANAGER, AUDITOR, ADMIN)
# Statistics and the audit trail are read by management and by the QA lead, who opens and
# disposes of the non-conformances the control charts signal and answers for the records.
STATS_READERS = (QA_LEAD, MANAGER, AUDITOR, ADMIN)
AUDIT_READERS = (QA_LEAD, AUDITOR, ADMIN)
# Raw logs are evidence: QA and the auditors read them (managers see figures, not logs).
RAW_READERS = (QA_OPERATOR, QA_LEAD, AUDITOR, ADMIN)


def user_roles(user) -> frozenset[str]:
    """Roles of ``user``; a superuser holds them all. Cached on the user object per request."""
    if user is None or not user.is_authenticated or not user.is_active:
        return frozenset()
    cached = getattr(user, "_dynerr_roles", None)
    if cached is None:
        if user.is_superuser:
            cached = frozenset(ALL_ROLES)
        else:
            cached = frozenset(
                n for n in user.groups.values_list("name", flat=True) if n in ALL_ROLES
            )
        user._dynerr_roles = cached
    return cached


def has_role(user, roles) -> bool:
    return bool(user_roles(user) & frozenset(roles))
