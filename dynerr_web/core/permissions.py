"""Role checks for DRF endpoints and HTML views. Default deny: a view that declares no roles
is reachable by nobody, so a forgotten declaration fails closed."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from django.contrib.auth.mixins import AccessMixin
from django.core.exceptions import PermissionDenied
from rest_framework.permissions import SAFE_METHODS, BasePermission

from .roles import has_role

if TYPE_CHECKING:
    # for the type checker the mixin is what it always runs as: the front of a View's MRO
    from django.views import View as _ViewBase
else:
    _ViewBase = object


def _roles_for(view, method: str) -> tuple[str, ...]:
    if method in SAFE_METHODS:
        return tuple(getattr(view, "read_roles", ()))
    action = getattr(view, "action", None)
    per_action = getattr(view, "action_roles", {}) or {}
    if action in per_action:
        return tuple(per_action[action])
    return tuple(getattr(view, "write_roles", ()))


class RolePermission(BasePermission):
    """Allows a request when the user holds one of the view's roles for that method."""

    message = "Your role does not allow this."

    def has_permission(self, request, view) -> bool:
        user = request.user
        if not (user and user.is_authenticated):
            return False
        return has_role(user, _roles_for(view, request.method))


class RoleRequiredMixin(AccessMixin, _ViewBase):
    """HTML views: ``read_roles`` for GET/HEAD, ``write_roles`` for everything else."""

    read_roles: tuple[str, ...] = ()
    write_roles: tuple[str, ...] = ()
    raise_exception = True

    def dispatch(self, request, *args, **kwargs):
        if not request.user.is_authenticated:
            return self.handle_no_permission()
        if not has_role(request.user, _roles_for(self, request.method)):
            raise PermissionDenied
        return super().dispatch(request, *args, **kwargs)


def role_required(read=(), write=()):
    """Decorator for function views, same rule as :class:`RoleRequiredMixin`."""

    class _Decl:
        read_roles = tuple(read)
        write_roles = tuple(write)

    def decorator(func):
        def wrapper(request, *args, **kwargs):
            if not request.user.is_authenticated:
                from django.contrib.auth.views import redirect_to_login

                return redirect_to_login(request.get_full_path())
            if not has_role(request.user, _roles_for(_Decl, request.method)):
                raise PermissionDenied
            return func(request, *args, **kwargs)

        wrapper.__name__ = func.__name__
        wrapper.__doc__ = func.__doc__
        # declared on the function as on a class view (tests/web/core read them off every route)
        view: Any = wrapper
        view.read_roles = _Decl.read_roles
        view.write_roles = _Decl.write_roles
        return wrapper

    return decorator
