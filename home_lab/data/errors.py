"""The one exception type for bad input data."""

from __future__ import annotations

from pathlib import Path


class DataError(ValueError):
    """Bad input: names the file, the field and what was expected.

    Attributes:
        path: the offending file or folder.
        field: the column, tag or key that is wrong ("" when the whole file is).
        reason: a short machine-friendly reason, used to count skipped sequences.
    """

    def __init__(self, path: Path | str, field: str, message: str, reason: str = "") -> None:
        self.path = Path(path)
        self.field = field
        self.reason = reason or field or "invalid"
        self.message = message
        where = f"{self.path}" + (f" [{field}]" if field else "")
        super().__init__(f"{where}: {message}")

    def __reduce__(self) -> tuple[type, tuple[Path, str, str, str]]:
        # keeps the exception picklable across worker processes
        return (DataError, (self.path, self.field, self.message, self.reason))
