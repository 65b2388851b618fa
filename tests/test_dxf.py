"""Floor plans from CAD drawings (DXF through ezdxf)."""

from __future__ import annotations

from pathlib import Path

import ezdxf
import numpy as np
import pytest
import yaml

import camplan
from camplan.study import Study, parse_study

ROOT = Path(__file__).resolve().parents[1]
SHOP = ROOT / "environments" / "shop_dxf.yaml"


def test_bundled_dxf_study_loads_in_metres():
    study = camplan.load_study(SHOP)
    environment = study.environment
    assert environment.bounds == pytest.approx((0, 0, 16, 10))
    assert environment.wall_height == 3.0
    names = sorted(o.name.split()[0] for o in environment.obstacles)
    assert names == ["columns", "columns", "shelves", "shelves", "shelves", "walls"]
    shelves = [o for o in environment.obstacles if o.name.startswith("shelves")]
    assert all(o.height == 1.8 for o in shelves)
    assert sum(o.footprint.area for o in shelves) == pytest.approx(3 * 0.8 * 5.0)
    columns = [o for o in environment.obstacles if o.name.startswith("columns")]
    assert columns[0].footprint.area == pytest.approx(np.pi * 0.25**2, rel=0.01)
    partition = next(o for o in environment.obstacles if o.name.startswith("walls"))
    assert partition.footprint.area == pytest.approx(0.1 * 3.5)
    assert environment.mesh.is_watertight or len(environment.mesh.faces) > 0
    # nobody stands inside a shelf; the matrix builds
    xy = study.targets.positions[:, :2]
    inside_shelf = (xy[:, 0] > 2.5) & (xy[:, 0] < 3.3) & (xy[:, 1] > 2) & (xy[:, 1] < 7)
    assert not inside_shelf.any()
    assert study.visibility().matrix.nnz > 0


def test_the_sample_dxf_is_what_its_script_makes(tmp_path, monkeypatch):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_shop_dxf",
                                                  ROOT / "environments" / "make_shop_dxf.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "__file__", str(tmp_path / "make_shop_dxf.py"))
    made = ezdxf.readfile(module.main())
    bundled = ezdxf.readfile(ROOT / "environments" / "shop_floor.dxf")

    def summary(document):
        return sorted((e.dxftype(), e.dxf.layer) for e in document.modelspace())
    assert summary(made) == summary(bundled)


def _document(tmp_path, layers, dxf="plan.dxf", **environment):
    document = yaml.safe_load(SHOP.read_text())
    document["environment"] = {"dxf": dxf, "units": "mm", "layers": layers, **environment}
    return document


def _plan(tmp_path, draw):
    drawing = ezdxf.new()
    draw(drawing.modelspace())
    drawing.saveas(tmp_path / "plan.dxf")


def _error(tmp_path, document) -> str:
    with pytest.raises(camplan.StudyError) as caught:
        Study.from_spec(parse_study(yaml.safe_dump(document), "s.yaml"), tmp_path)
    assert "\n" not in str(caught.value)
    return str(caught.value)


def _room(space):
    space.add_lwpolyline([(0, 0), (8000, 0), (8000, 6000), (0, 6000)], close=True,
                         dxfattribs={"layer": "walls"})


def test_inches_and_an_open_polyline_wall(tmp_path):
    def draw(space):
        space.add_lwpolyline([(0, 0), (400, 0), (400, 300), (0, 300)], close=True,
                             dxfattribs={"layer": "outline"})
        space.add_lwpolyline([(200, 0), (200, 150)], close=False, dxfattribs={"layer": "outline"})
    _plan(tmp_path, draw)
    document = _document(tmp_path, {"outline": {"height": 3.2, "role": "walls"}})
    document["environment"]["units"] = "in"
    study = Study.from_spec(parse_study(yaml.safe_dump(document), "s.yaml"), tmp_path)
    assert study.environment.bounds == pytest.approx((0, 0, 400 * 0.0254, 300 * 0.0254))
    assert len(study.environment.obstacles) == 1


@pytest.mark.parametrize(("layers", "draw", "message"), [
    ({"walls": {"height": 3}}, None, "DXF file not found"),
    ({"walls": {"height": 3}, "nothing": {"height": 1}}, _room, "layer 'nothing' has no"),
    ({"shelves": {"height": 1}},
     lambda s: s.add_circle((1000, 1000), 200, dxfattribs={"layer": "shelves"}),
     "no walls layer"),
    ({"walls": {"height": 3}},
     lambda s: s.add_line((0, 0), (1000, 0), dxfattribs={"layer": "walls"}),
     "no closed outline"),
])
def test_dxf_errors_name_the_field(tmp_path, layers, draw, message):
    if draw is not None:
        _plan(tmp_path, draw)
    text = _error(tmp_path, _document(tmp_path, layers))
    assert "environment." in text and message in text


def test_garbage_dxf_and_spec_conflicts(tmp_path):
    (tmp_path / "plan.dxf").write_text("this is not a drawing")
    assert "failed to load" in _error(tmp_path, _document(tmp_path, {"walls": {"height": 3}}))
    both = _document(tmp_path, {"walls": {"height": 3}}, boundary=[[0, 0], [1, 0], [1, 1]],
                     wall_height=3)
    with pytest.raises(camplan.StudyError, match="either a dxf file"):
        parse_study(yaml.safe_dump(both), "s.yaml")
    no_layers = _document(tmp_path, {})
    with pytest.raises(camplan.StudyError, match="needs layers"):
        parse_study(yaml.safe_dump(no_layers), "s.yaml")
    bad_units = _document(tmp_path, {"walls": {"height": 3}}, units="furlong")
    with pytest.raises(camplan.StudyError, match=r"environment\.units"):
        parse_study(yaml.safe_dump(bad_units), "s.yaml")
