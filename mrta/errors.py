"""The project's exceptions: one root class, so callers can catch every input error at once."""

from __future__ import annotations


class MrtaError(Exception):
    """Root of every error mrta raises on purpose (bad input, impossible instance, bad option)."""


class InstanceError(MrtaError):
    """An instance file or value breaks a rule of SPEC §3.

    The message names the file (when there is one), the field and what was expected.
    """

    def __init__(self, message: str, *, field: str | None = None, file: str | None = None):
        self.reason = message
        self.field = field
        self.file = file
        super().__init__(self._format())

    def _format(self) -> str:
        where = ": ".join(p for p in (self.file, self.field) if p)
        return f"{where}: {self.reason}" if where else self.reason

    def in_file(self, file: str) -> InstanceError:
        """The same error, now naming the file it came from."""
        return InstanceError(self.reason, field=self.field, file=self.file or file)


class SolutionError(MrtaError):
    """A solution file cannot be read (not JSON, wrong shape, wrong types)."""
