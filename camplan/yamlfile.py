"""Reading the YAML files users write (studies, placements): text in, plain data out, or a
one-line `StudyError`.

Keys are read as the strings they are written as (YAML 1.1 would read the key ``on`` as
the boolean true), a key given twice in one mapping is an error (YAML would silently keep the
last), and a file that is not UTF-8 text is refused with the offending byte.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from camplan.errors import StudyError


class _Loader(yaml.SafeLoader):
    """SafeLoader with string keys and no duplicate keys."""


def _mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    result: dict = {}
    for key_node, value_node in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            key = key_node.value  # as written: "on" stays "on", "1" stays "1"
        else:
            raise _KeyProblem("a key must be a plain name, not a list or mapping", "",
                              key_node.start_mark.line + 1)
        if key in result:
            raise _KeyProblem("duplicate key", key, key_node.start_mark.line + 1)
        result[key] = loader.construct_object(value_node, deep=deep)
    return result


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


class _KeyProblem(Exception):
    def __init__(self, problem: str, key: str, line: int) -> None:
        super().__init__(problem)
        self.problem, self.key, self.line = problem, key, line


def parse_yaml(text: str, path: str) -> Any:
    """The data of YAML ``text``; problems become a one-line `StudyError` for ``path``."""
    try:
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except _KeyProblem as error:
        field = error.key or f"line {error.line}"
        raise StudyError(f"{error.problem} (line {error.line})", field=field,
                         path=path) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "YAML"
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise StudyError(f"invalid YAML ({problem})", field=where, path=path) from None
    except RecursionError:
        raise StudyError("invalid YAML (nested too deeply)", field="YAML", path=path) from None


def read_yaml(path: str | Path, what: str) -> Any:
    """Read and parse the YAML file ``path`` (a ``what``: "study file", "placement file")."""
    path = Path(path)
    if not path.exists():
        raise StudyError(f"{what} not found", path=str(path))
    if not path.is_file():
        raise StudyError(f"{what} is not a regular file", path=str(path))
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise StudyError(f"cannot read the {what} ({error.strerror or error})",
                         path=str(path)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise StudyError(f"not UTF-8 text (byte 0x{raw[error.start]:02x} at offset "
                         f"{error.start}); a {what} is YAML text", field="encoding",
                         path=str(path)) from None
    if "\x00" in text:
        raise StudyError(f"contains a NUL byte; a {what} is YAML text", field="encoding",
                         path=str(path))
    return parse_yaml(text, str(path))
