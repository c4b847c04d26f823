"""Exceptions that carry the name of the offending input field."""


class ConfigError(ValueError):
    """Invalid user input: a scenario field, a layout file or a sweep key.

    The CLI turns it into one line ``commsim: error: FIELD: MESSAGE`` and exit status 2.
    """

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class LayoutError(ConfigError):
    """An obstacle layout that cannot be read or cannot be placed."""
