"""Errors that name the file, the field and the problem on one line."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from a user: a file, an option or an object built from them.

    The message is always one line: ``FILE-OR-OPTION: FIELD: PROBLEM``, so the CLI can print it
    as is (``camplan: `` in front, exit status 2).
    """

    def __init__(self, problem: str, *, field: str = "", path: str | None = None) -> None:
        self.problem = " ".join(str(problem).split())
        self.field = _printable(field)
        self.path = None if path is None else _printable(path)
        super().__init__(self._format())

    def _format(self) -> str:
        parts = [p for p in (self.path, self.field) if p]
        return ": ".join([*parts, self.problem])

    def with_path(self, path: str) -> InputError:
        """The same error, attributed to ``path`` (the file it came from)."""
        return type(self)(self.problem, field=self.field, path=path)


class StudyError(InputError):
    """A study or placement file (or an object built from one) is invalid."""


class MatrixFileError(InputError):
    """A visibility-matrix file (.npz) is missing, corrupt or inconsistent."""


class SizeError(InputError):
    """The work a study asks for is over a documented size limit (see `camplan.sizing`)."""


def _printable(text: str) -> str:
    """``text`` with control characters escaped, so a message stays on one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def field_path(location: tuple) -> str:
    """Dotted field path of a pydantic error location: ``('mounts', 0, 'yaw')`` → ``mounts[0].yaw``.
    """
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        elif isinstance(part, str) and not part.isidentifier():  # "a b", "\n": quoted
            text += f"[{part!r}]"
        else:
            text += f".{part}" if text else str(part)
    return text


class InfeasibleError(Exception):
    """The problem is proven infeasible (the CLI's exit status 1). One-line message."""


class NoAnswerError(Exception):
    """A solver returned no placement without proving infeasibility (time limit, solver
    error): the CLI's exit status 3. One-line message."""
