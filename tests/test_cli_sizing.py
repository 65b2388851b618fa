"""Size estimates (camplan.sizing): upper bounds that stay close for the bundled studies, and
refusals that name what helps, before anything is generated."""

from __future__ import annotations

from pathlib import Path

import pytest

import camplan
from camplan.errors import SizeError
from camplan.sizing import check_monte_carlo

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "environments").glob("*.yaml"))


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_estimates_bound_the_generated_sizes(path: Path) -> None:
    study = camplan.load_study(path)
    size = study.size
    assert len(study.candidates) <= size.candidates <= 2 * len(study.candidates)
    assert len(study.targets) <= size.targets <= 2 * len(study.targets)
    assert size.pairs == size.candidates * size.targets
    assert size.matrix_bytes > 0 and size.seconds > 0


def test_a_study_over_the_limit_is_refused_before_generation(tmp_path: Path) -> None:
    text = (ROOT / "environments" / "room10.yaml").read_text()
    path = tmp_path / "fine.yaml"
    path.write_text(text.replace("spacing: 1.0}", "spacing: 0.0001}"))
    with pytest.raises(SizeError) as caught:
        camplan.load_study(path, max_pairs=1e9, max_memory=4e9)
    message = str(caught.value)
    assert message.startswith(f"{path}: size: ") and "--max-pairs" in message
    with pytest.raises(SizeError, match="--max-memory"):
        camplan.load_study(tmp_path / "fine.yaml", max_pairs=1e30, max_memory=4e9)


def test_monte_carlo_samples_are_sized_too() -> None:
    assert check_monte_carlo(50_000, 8) < 60
    with pytest.raises(SizeError, match="--samples"):
        check_monte_carlo(10**10, 8)
