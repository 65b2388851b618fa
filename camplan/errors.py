"""Errors that name the file, the field and the problem on one line."""

from __future__ import annotations


class StudyError(ValueError):
    """A study file (or an object built from one) is invalid.

    The message is always one line: ``FILE: FIELD: PROBLEM``, so the CLI can print it as is.
    """

    def __init__(self, problem: str, *, field: str = "", path: str | None = None) -> None:
        self.problem = " ".join(str(problem).split())
        self.field = field
        self.path = path
        super().__init__(self._format())

    def _format(self) -> str:
        parts = [p for p in (self.path, self.field) if p]
        return ": ".join([*parts, self.problem])

    def with_path(self, path: str) -> StudyError:
        """The same error, attributed to ``path`` (the study file)."""
        return StudyError(self.problem, field=self.field, path=path)


def field_path(location: tuple) -> str:
    """Dotted field path of a pydantic error location: ``('mounts', 0, 'yaw')`` → ``mounts[0].yaw``.
    """
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text
