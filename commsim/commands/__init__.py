"""Subcommands of the ``commsim`` CLI, one module each (``add_parser`` and ``main``)."""
