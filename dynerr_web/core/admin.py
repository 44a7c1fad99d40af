"""The Django admin, for the admin role.

The admin site lets in active users holding the ``admin`` role (a Django group; superusers
hold every role), whether or not they have ``is_staff``. Immutable records (raw files, analysis
results, audit entries) are shown read-only; everything the admin changes is audited by the
model signals like any other change.
"""

from __future__ import annotations

import types

from django.contrib import admin
from django.contrib.auth.admin import GroupAdmin, UserAdmin
from django.contrib.auth.models import Group, User
from rest_framework.authtoken.admin import TokenAdmin
from rest_framework.authtoken.models import TokenProxy

from .lockout import LockoutAdminAuthenticationForm
from .models import AuditCapture, AuditEntry, IdempotencyKey
from .roles import ADMINS, has_role

__all__ = ["ReadOnlyAdmin", "ReadOnlyTabularInline", "RoleAdmin", "RolePermissionsMixin"]


def _site_has_permission(self, request) -> bool:
    return bool(request.user.is_active and has_role(request.user, ADMINS))


# replaced on the default site instance: a method assignment is the intent here
admin.site.has_permission = types.MethodType(_site_has_permission, admin.site)  # type: ignore[method-assign]
admin.site.site_header = "dynerr administration"
admin.site.login_form = LockoutAdminAuthenticationForm  # the login page's lockout, too
admin.site.site_title = "dynerr admin"


class RolePermissionsMixin:
    """Full access for the admin role, none for anyone else."""

    def _ok(self, request) -> bool:
        return bool(request.user.is_active and has_role(request.user, ADMINS))

    def has_module_permission(self, request):
        return self._ok(request)

    def has_view_permission(self, request, obj=None):
        return self._ok(request)

    def has_add_permission(self, request):
        return self._ok(request)

    def has_change_permission(self, request, obj=None):
        return self._ok(request)

    def has_delete_permission(self, request, obj=None):
        return self._ok(request)


class RoleAdmin(RolePermissionsMixin, admin.ModelAdmin):
    """Full access for the admin role, none for anyone else."""


class ReadOnlyAdmin(RoleAdmin):
    """Shown to the admin role, changed by nobody (records that must stay as written)."""

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


class RoleTabularInline(admin.TabularInline):
    def has_view_permission(self, request, obj=None):
        return bool(request.user.is_active and has_role(request.user, ADMINS))

    has_change_permission = has_view_permission
    has_add_permission = has_view_permission
    has_delete_permission = has_view_permission


class ReadOnlyTabularInline(admin.TabularInline):
    extra = 0
    can_delete = False

    def has_view_permission(self, request, obj=None):
        return bool(request.user.is_active and has_role(request.user, ADMINS))

    def has_add_permission(self, request, obj=None):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


@admin.register(IdempotencyKey)
class IdempotencyKeyAdmin(ReadOnlyAdmin):
    list_display = ("user", "scope", "key", "object_id", "created_at")
    search_fields = ("key",)
    list_select_related = ("user",)


@admin.register(AuditEntry)
class AuditEntryAdmin(ReadOnlyAdmin):
    list_display = ("seq", "at", "actor_username", "action", "model", "object_pk", "object_repr")
    list_filter = ("action", "model")
    search_fields = ("object_repr", "actor_username", "object_pk", "reason")
    date_hierarchy = "at"


@admin.register(AuditCapture)
class AuditCaptureAdmin(ReadOnlyAdmin):
    """Row changes captured by the PostgreSQL triggers (core.capture), read-only."""

    list_display = ("id", "at", "op", "table_name", "row_pk", "db_user", "entry_seq")
    list_filter = ("op", "table_name")
    search_fields = ("table_name", "row_pk", "object_pk", "db_user")


# Users, their roles (groups) and API tokens are the admin role's to manage too.
for _model, _base in ((User, UserAdmin), (Group, GroupAdmin), (TokenProxy, TokenAdmin)):
    if admin.site.is_registered(_model):
        admin.site.unregister(_model)
    admin.site.register(_model, type(f"Role{_base.__name__}", (RolePermissionsMixin, _base), {}))
