"""The lab's admin pages (Django's autodiscovery imports an app's ``admin`` module)."""

from .benches import admin as benches_admin  # noqa: F401
from .seastates import admin as seastates_admin  # noqa: F401
from .standards import admin as standards_admin  # noqa: F401
