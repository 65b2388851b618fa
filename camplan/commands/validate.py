"""`camplan validate`: check a study file, print its size estimate and every warning, and
build nothing (no matrix, no solve)."""

from __future__ import annotations

import typer

from camplan.commands._common import (
    JsonOption,
    MaxMemoryOption,
    MaxPairsOption,
    StudyArgument,
    dumps,
    key_value_table,
    parse_bytes,
    quiet,
    say,
    warn_all,
)
from camplan.sizing import DEFAULT_MAX_MEMORY, DEFAULT_MAX_PAIRS


def validate(
    study_path: StudyArgument,
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    as_json: JsonOption = False,
) -> None:
    """Check a study: every field, its estimated size (candidates × targets, pairs, matrix
    bytes, seconds) against the limits, and every warning — without building the matrix."""
    quiet(as_json)
    from camplan.environment import Environment
    from camplan.sizing import check_size, estimate_study
    from camplan.study import Study, validate_study
    from camplan.suspicious import study_warnings
    from camplan.yamlfile import read_yaml

    spec = validate_study(read_yaml(study_path, "study file"), str(study_path))
    try:
        environment = Environment.from_spec(spec.environment, study_path.parent)
    except Exception as error:
        if hasattr(error, "with_path"):
            raise error.with_path(str(study_path)) from None
        raise
    size = estimate_study(spec, environment)
    memory = parse_bytes(max_memory) if max_memory is not None else DEFAULT_MAX_MEMORY
    report = {"study": spec.name or study_path.stem, "estimate": size.as_dict(),
              "limits": {"max_pairs": max_pairs, "max_memory": memory}}
    say(as_json, key_value_table(f"{report['study']}: size estimate (upper bounds)",
                                 size.rows()))
    check_size(size, max_pairs, memory, path=str(study_path))
    study = Study.from_spec(spec, study_path.parent, name=study_path.stem, path=study_path)
    warnings = study_warnings(study)
    warn_all(warnings)
    report.update(candidates=len(study.candidates), targets=len(study.targets),
                  warnings=warnings)
    if as_json:
        typer.echo(dumps(report))
    say(as_json, f"{study_path}: valid; {len(study.candidates):,} candidates × "
                 f"{len(study.targets):,} target samples; {len(warnings)} warning"
                 f"{'' if len(warnings) == 1 else 's'}")


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(validate)
