"""Hypothesis fuzzing of the study loader: any bytes, and any value at any field of a valid
study, give a study or one `InputError` line — never another exception."""

from __future__ import annotations

import copy
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camplan.errors import InputError
from camplan.study import Study, validate_study
from camplan.yamlfile import parse_yaml, read_yaml

HERE = Path(__file__).resolve().parent / "bad_inputs"
BASE = parse_yaml((HERE / "tiny.yaml").read_text(), "tiny.yaml")
SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*prefix, index))


PATHS = [path for path in _paths(BASE) if path]


def _one_line(error: InputError) -> None:
    assert "\n" not in str(error) and str(error).strip() == str(error)


def _load(document) -> None:
    try:
        spec = validate_study(document, "fuzz.yaml")
        Study.from_spec(spec, HERE, name="fuzz", max_pairs=2e6, max_memory=1e8)
    except InputError as error:
        _one_line(error)


@SETTINGS
@given(path=st.sampled_from(PATHS), value=values)
def test_any_value_at_any_field(path, value) -> None:
    document = copy.deepcopy(BASE)
    target = document
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    _load(document)


@SETTINGS
@given(path=st.sampled_from(PATHS), key=st.text(max_size=10), value=values)
def test_any_extra_key(path, key, value) -> None:
    document = copy.deepcopy(BASE)
    target = document
    for part in path:
        if isinstance(target, dict | list):
            target = target[part]
    if isinstance(target, dict):
        target[key] = value
    _load(document)


@SETTINGS
@given(raw=st.binary(max_size=300))
def test_any_bytes(raw: bytes, tmp_path_factory) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "study.yaml"
    path.write_bytes(raw)
    try:
        _load(read_yaml(path, "study file"))
    except InputError as error:
        _one_line(error)


@SETTINGS
@given(text=st.text(alphabet=st.sampled_from(list("{}[]:,-?&*!|>'\"#\n\t abc01.")),
                    max_size=120))
def test_any_yaml_punctuation(text: str) -> None:
    try:
        _load(parse_yaml(text, "fuzz.yaml"))
    except InputError as error:
        _one_line(error)
