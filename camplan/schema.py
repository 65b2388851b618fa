"""The one base class of every study-file section: what "valid" means for any field.

`StrictSpec` forbids unknown fields, freezes the object, refuses NaN and infinity in every
float (a field that means "unbounded" opts out explicitly) and refuses a YAML boolean where a
number or a list of numbers is expected (pydantic would read ``true`` as 1.0).
"""

from __future__ import annotations

import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator


def _mentions_bool(annotation: Any) -> bool:
    if annotation is bool:
        return True
    return any(_mentions_bool(arg) for arg in typing.get_args(annotation))


def _holds_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, list | tuple) and any(_holds_bool(item) for item in value)


class StrictSpec(BaseModel):
    """A study-file section: unknown fields, NaN/infinity and booleans-as-numbers are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_booleans_as_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name) if isinstance(name, str) else None
                if field is not None and _holds_bool(value) and not _mentions_bool(
                        field.annotation):
                    # "field: problem" lets parse_study name the field
                    raise ValueError(f"{name}: expected a number, not the YAML boolean "
                                     f"{str(value).lower()!r}")
        return data


__all__ = ["StrictSpec"]
