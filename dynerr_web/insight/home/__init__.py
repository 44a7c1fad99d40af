"""The top app: the role start pages and the ``demo_data`` command, above every domain app."""
