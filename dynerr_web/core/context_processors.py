from .roles import LABELS, RAW_READERS, user_roles


def roles(request):
    r = user_roles(getattr(request, "user", None))
    return {
        "user_roles": r,
        "user_role_labels": [LABELS[x] for x in sorted(r)],
        "can_download_raw": bool(r & frozenset(RAW_READERS)),
    }
