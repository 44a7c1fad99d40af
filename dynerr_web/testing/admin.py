"""The testing context's admin pages (Django's autodiscovery imports an app's ``admin``)."""

from .benchruns import admin as benchruns_admin  # noqa: F401
from .seatrials import admin as seatrials_admin  # noqa: F401
from .typetests import admin as typetests_admin  # noqa: F401
