"""Errors of fault specification."""


class FaultSpecError(ValueError):
    """A fault spec refused by the catalog; `field` is the path of the offending field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
