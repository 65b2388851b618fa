"""Study files: the bundled studies load; bad files give one-line errors naming file and field;
meshes and mount rules; the requirement rules (requirement + visibility matrix → problem).
Target sampling is in test_study_sampling.py."""

from __future__ import annotations

import copy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
import trimesh
import yaml
from study_documents import BASE

import camplan
from camplan import StudyError
from camplan.study import Study, parse_study, problem_from_visibility

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "environments").glob("*.yaml"))


def write(tmp_path: Path, document, name="study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else yaml.safe_dump(document))
    return path


def study_from(tmp_path, change=None) -> camplan.Study:
    document = copy.deepcopy(BASE)
    if change is not None:
        change(document)
    return camplan.load_study(write(tmp_path, document))


# ---------------------------------------------------------------------- bundled studies
@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.stem)
def test_every_bundled_study_loads(path):
    study = camplan.load_study(path)
    assert study.name == path.stem and study.path == path
    cand, tgt, env = study.candidates, study.targets, study.environment
    assert len(cand) > 0 and len(tgt) > 0
    assert study.camera_types and study.requirement.k >= 1
    # candidates lie in free space; target samples where a person can stand
    assert env.contains(cand.position).all()
    assert env.floor_free(tgt.position[:, :2], tgt.position[0, 2]).all()
    assert np.allclose(tgt.position[:, 2], study.spec.targets.height)
    # one location id per distinct position
    _, by_position = np.unique(np.round(cand.position, 3), axis=0, return_inverse=True)
    _, by_location = np.unique(cand.location, return_inverse=True)
    np.testing.assert_array_equal(by_position.ravel(), by_location.ravel())
    assert np.all((cand.pitch >= -np.pi / 2) & (cand.pitch <= np.pi / 2))
    assert np.all((cand.yaw >= 0) & (cand.yaw < 2 * np.pi))
    if study.spec.targets.traffic is None:
        assert np.all(tgt.weight == 1.0) and study.prior is None
    else:  # weights from the traffic prior, mean 1
        assert study.prior is not None and tgt.weight.mean() == pytest.approx(1.0)
    if study.spec.targets.occlusion is None:
        assert np.isnan(tgt.beta_start).all()
    else:
        assert np.isfinite(tgt.beta_start).all()


def test_bundled_study_sizes_match_their_descriptions():
    by_name = {p.stem: camplan.load_study(p) for p in STUDIES}
    square = by_name["square"]
    assert len(np.unique(square.candidates.location)) == 28
    assert len(square.candidates) == 28 * 8
    assert square.targets.n_positions == 49 and len(square.targets) == 49 * 8
    room10 = by_name["room10"]
    assert len(room10.candidates) == 40 * 8  # 10 positions a wall, 8 yaws
    assert room10.candidates.fx[0] == pytest.approx(8e-3 / 5.6e-6)
    assert room10.targets.min_pixels == 5 and room10.targets.half_width == pytest.approx(0.1)
    lab = by_name["lab"]
    # wall positions behind the shelf (x < 0.45, 0.6 < y < 3.1 on the west wall) are dropped
    west = lab.candidates.position[:, 0] < 0.5
    assert not np.any(west & (lab.candidates.position[:, 1] > 0.6)
                      & (lab.candidates.position[:, 1] < 3.1))
    assert lab.targets.occluder_width == pytest.approx(np.radians(65))
    assert lab.targets.guaranteed_occluder == pytest.approx(np.radians(45))
    np.testing.assert_allclose(np.degrees(np.unique(lab.targets.beta_start)),
                               [0, 20, 40, 60, 80, 100, 115])
    office = by_name["office_mesh"]
    assert office.environment.extra_meshes
    assert set(office.candidates.type_names) == {"wide", "tele"}
    assert set(np.round(np.degrees(office.candidates.pitch))) == {-35, -60, -15, -30}
    assert office.targets.min_pixels == pytest.approx(62.5 * 0.2)  # DORI observe
    assert office.requirement.coverage == 0.9
    for name in ("complex1", "complex2"):
        assert (by_name[name].targets.region >= 0).any()


# ---------------------------------------------------------------------- bad study files
def _set(*keys_and_value):
    *keys, value = keys_and_value

    def change(document):
        node = document
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return change


def _delete(*keys):
    def change(document):
        node = document
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]
    return change


def _garbage_mesh(name, content):
    def change(document, tmp_path):
        (tmp_path / name).write_bytes(content)
        document["environment"]["meshes"] = [{"file": name}]
    return change


BOW_TIE = [[0, 0], [6, 5], [6, 0], [0, 5]]
BAD = [
    # (id, text or change, the field path named in the message, problem substring)
    ("invalid-yaml", "environment: [unclosed\nmounts: {", "line 2", "invalid YAML"),
    ("tab-indent", "name: x\n\tenvironment: 1\n", "line 2", "invalid YAML"),
    ("not-a-mapping", "- just\n- a list\n", None, "must be a YAML mapping"),
    ("scalar", "42\n", None, "must be a YAML mapping"),
    ("empty-file", "", None, "must be a YAML mapping"),
    ("missing-targets", _delete("targets"), "targets", "required"),
    ("missing-wall-height", _delete("environment", "wall_height"), "environment.wall_height",
     "required"),
    ("missing-spacing", _delete("targets", "sampling", "spacing"), "targets.sampling",
     "spacing"),
    ("unknown-top-field", _set("colour", "red"), "colour", "unknown field"),
    ("unknown-nested-field", _set("environment", "colour", "red"), "environment.colour",
     "unknown field"),
    ("unknown-mount-field", _set("mounts", 0, "spacingg", 1), "mounts[0].spacingg",
     "unknown field"),
    ("bow-tie-boundary", _set("environment", "boundary", BOW_TIE), "environment.boundary",
     "invalid polygon"),
    ("bow-tie-obstacle",
     _set("environment", "obstacles", 0, "polygon", [[2, 2], [3, 3], [3, 2], [2, 3]]),
     "environment.obstacles[0].polygon", "invalid polygon"),
    ("two-point-polygon", _set("environment", "boundary", [[0, 0], [1, 1]]),
     "environment.boundary", "at least 3 points"),
    ("obstacle-outside",
     _set("environment", "obstacles", 0, "polygon", [[5, 2], [7, 2], [7, 3], [5, 3]]),
     "environment.obstacles[0]", "outside the boundary"),
    ("zero-obstacle-height", _set("environment", "obstacles", 0, "height", 0),
     "environment.obstacles[0].height", "positive"),
    ("negative-obstacle-height", _set("environment", "obstacles", 0, "height", -1.5),
     "environment.obstacles[0].height", "positive"),
    ("zero-wall-height", _set("environment", "wall_height", 0), "environment.wall_height",
     "positive"),
    ("negative-base", _set("environment", "obstacles", 0, "base", -1),
     "environment.obstacles[0].base", "greater than or equal"),
    ("unknown-mesh-file", _set("environment", "meshes", [{"file": "nowhere.obj"}]),
     "environment.meshes[0].file", "not found"),
    ("garbage-obj", _garbage_mesh("broken.obj", b"this is not\nan OBJ file\n"),
     "environment.meshes[0].file", "mesh"),
    ("garbage-stl", _garbage_mesh("broken.stl", b"solid nothing\nnot facets\n"),
     "environment.meshes[0].file", "mesh"),
    ("binary-garbage-stl", _garbage_mesh("noise.stl", bytes(range(256)) * 3),
     "environment.meshes[0].file", "mesh"),
    ("opening-off-boundary",
     _set("environment", "openings", [{"segment": [[2, 1], [3, 1]]}]),
     "environment.openings[0].segment", "on the boundary"),
    ("mount-outside", _set("mounts", [{"kind": "points", "points": [[10, 10, 1]]}]), "mounts",
     "no candidate"),
    ("mount-inside-obstacle", _set("mounts", [{"kind": "points", "points": [[2.5, 2.5, 1]]}]),
     "mounts", "no candidate"),
    ("mount-above-walls", _set("mounts", 0, "height", 3.5), "mounts", "no candidate"),
    ("no-mounts", _set("mounts", []), "mounts", "at least one mount"),
    ("wall-mount-without-spacing", _delete("mounts", 0, "spacing"), "mounts[0]",
     "height and spacing"),
    ("unknown-camera-type", _set("mounts", 0, "camera_types", ["nope"]),
     "mounts[0].camera_types", "unknown camera type"),
    ("duplicate-camera-type",
     _set("camera_types", [{"name": "c", "resolution": [640, 480], "hfov_deg": 60}] * 2),
     "camera_types", "unique"),
    ("no-camera-types", _set("camera_types", []), "camera_types", "at least one camera type"),
    ("bad-yaw", _set("mounts", 0, "yaw", "many"), "mounts[0].yaw", "integer"),
    ("bad-pitch", _set("mounts", 0, "pitch_deg", [-120]), "mounts[0].pitch_deg", "within"),
    ("cameras-and-coverage", _set("requirement", {"k": 1, "cameras": 3, "coverage": 0.9}),
     "requirement", "either cameras"),
    ("coverage-above-one", _set("requirement", {"coverage": 1.5}), "requirement.coverage",
     "less than or equal"),
    ("hfov-and-focal-length",
     _set("camera_types", 0, {"name": "cam", "resolution": [1280, 720], "hfov_deg": 60,
                              "focal_length_mm": 8, "pixel_pitch_um": 5.6}),
     "camera_types[0]", "either hfov_deg"),
    ("focal-length-without-pitch",
     _set("camera_types", 0, {"name": "cam", "resolution": [1280, 720], "focal_length_mm": 8}),
     "camera_types[0]", "pixel_pitch_um"),
    ("no-intrinsics", _set("camera_types", 0, {"name": "cam", "resolution": [1280, 720]}),
     "camera_types[0]", "either hfov_deg"),
    ("bad-depth-of-field", _set("camera_types", 0, "depth_of_field", [5, 1]),
     "camera_types[0]", "d_min < d_max"),
    ("two-thresholds", lambda d: d["targets"].update(dori="observe", min_pixels=5),
     "targets", "one resolution requirement"),
    ("unknown-dori", _set("targets", "dori", "admire"), "targets.dori", "detect"),
    ("beta-m-not-wider", _set("targets", "occlusion", {"beta_deg": 45, "beta_m_deg": 30}),
     "targets.occlusion", "larger than beta_deg"),
    ("beta-m-wider-than-view",
     _set("targets", "occlusion", {"beta_deg": 100, "beta_m_deg": 190}), "targets",
     "smaller than angle_of_view_deg"),
    ("random-without-count", _set("targets", "sampling", {"method": "random"}),
     "targets.sampling", "needs count"),
    ("bad-region", _set("targets", "regions", [{"polygon": BOW_TIE}]),
     "targets.regions[0].polygon", "invalid region polygon"),
    ("region-count-on-a-grid",
     _set("targets", "regions", [{"polygon": [[0, 0], [2, 0], [2, 2], [0, 2]], "count": 9}]),
     "targets.regions[0].count", "grid sampling"),
    ("region-spacing-with-random",
     lambda d: d["targets"].update(
         sampling={"method": "random", "count": 50},
         regions=[{"polygon": [[0, 0], [2, 0], [2, 2], [0, 2]], "spacing": 0.5}]),
     "targets.regions[0].spacing", "grid sampling"),
    ("targets-all-in-an-obstacle",
     lambda d: d.update(environment={
         "boundary": [[0, 0], [1, 0], [1, 1], [0, 1]], "wall_height": 3.0,
         "obstacles": [{"polygon": [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]],
                        "height": 2.0}]}),
     "targets.sampling", "no target sample"),
    ("floor-covered-by-a-low-obstacle",
     _set("environment", "obstacles", 0, {"polygon": [[0, 0], [6, 0], [6, 5], [0, 5]],
                                          "height": 0.5}),
     "targets.sampling", "no target sample"),
]


@pytest.mark.parametrize(("case", "field", "problem"), [c[1:] for c in BAD],
                         ids=[c[0] for c in BAD])
def test_bad_study_file_gives_a_one_line_error(tmp_path, case, field, problem):
    if isinstance(case, str):
        path = write(tmp_path, case)
    else:
        document = copy.deepcopy(BASE)
        if case.__code__.co_argcount == 2:
            case(document, tmp_path)
        else:
            case(document)
        path = write(tmp_path, document)
    with pytest.raises(StudyError) as caught:
        camplan.load_study(path)
    error = caught.value
    message = str(error)
    assert "\n" not in message and "\r" not in message
    assert message.startswith(f"{path}: "), message
    assert error.path == str(path)
    assert problem.lower() in message.lower(), message
    if field is None:
        assert message == f"{path}: {error.problem}"
    else:
        assert error.field == field, message
        assert message.startswith(f"{path}: {error.field}: "), message
    # one "FILE: FIELD: PROBLEM" line, no traceback noise or pydantic URLs
    assert "errors.pydantic.dev" not in message and "Traceback" not in message


def test_missing_study_file(tmp_path):
    with pytest.raises(StudyError, match="not found") as caught:
        camplan.load_study(tmp_path / "absent.yaml")
    assert str(tmp_path / "absent.yaml") in str(caught.value)


def test_parse_study_names_the_given_path():
    with pytest.raises(StudyError) as caught:
        parse_study("environment: 1\n", "memory.yaml")
    assert str(caught.value).startswith("memory.yaml: environment: ")


def test_valid_mesh_is_loaded_scaled_and_keeps_targets_out(tmp_path):
    # a 1 m cube written in millimetres, standing on the floor at (4.5, 2.5)
    box = trimesh.creation.box(extents=[1000, 1000, 1000])
    box.apply_translation([0, 0, 500])
    box.export(tmp_path / "crate.stl")

    def change(document):
        document["environment"]["meshes"] = [{"file": "crate.stl", "scale": 0.001,
                                              "translate": [4.5, 2.5, 0]}]

    study = study_from(tmp_path, change)
    (mesh,) = study.environment.extra_meshes
    np.testing.assert_allclose(mesh.bounds, [[4, 2, 0], [5, 3, 1]], atol=1e-9)
    xy = study.targets.positions[:, :2]
    inside = (np.abs(xy[:, 0] - 4.5) < 0.5) & (np.abs(xy[:, 1] - 2.5) < 0.5)
    assert not inside.any()
    assert study.targets.n_positions == 30 - 1 - 1  # 6 × 5 grid minus the box and the crate
    assert not study.environment.contains(np.array([[4.5, 2.5, 0.5]]))[0]
    assert study.environment.contains(np.array([[4.5, 2.5, 1.5]]))[0]


def test_wall_mount_flush_on_the_wall_is_kept(tmp_path):
    study = study_from(tmp_path, _set("mounts", 0, "offset", 0.0))
    flush = study.candidates.position
    # every position sits on the boundary, and sees into the room
    on_wall = np.isclose(flush[:, 0], 0) | np.isclose(flush[:, 0], 6) | \
        np.isclose(flush[:, 1], 0) | np.isclose(flush[:, 1], 5)
    assert on_wall.all()
    assert len(study.candidates) == len(study_from(tmp_path).candidates)
    assert study.visibility(progress=False).matrix.nnz > 0


# ---------------------------------------------------------------------- mount rules
def test_wall_mount_positions_yaws_and_locations(tmp_path):
    study = study_from(tmp_path)
    cand = study.candidates
    # 6 + 5 + 6 + 5 = 22 positions every metre, centred on each edge, 5 cm off the wall,
    # 3 yaws over 120° around the inward normal, one type
    assert len(np.unique(cand.location)) == 22 and len(cand) == 66
    south = cand.position[:, 1] < 0.5
    np.testing.assert_allclose(np.unique(cand.position[south, 0]), np.arange(6) + 0.5)
    np.testing.assert_allclose(cand.position[south, 1], 0.05)
    np.testing.assert_allclose(cand.position[:, 2], 2.5)
    np.testing.assert_allclose(np.unique(np.degrees(cand.yaw[south])), [50, 90, 130])
    # every camera looks into the room
    ahead = cand.position[:, :2] + 0.3 * cand.axis[:, :2]
    assert study.environment.inside_boundary(ahead).all()
    # poses at one position share its location id
    for location in np.unique(cand.location):
        rows = cand.location == location
        assert rows.sum() == 3
        assert np.ptp(cand.position[rows], axis=0).max() == 0


def test_points_and_ceiling_mounts_with_pitch_and_several_types(tmp_path):
    def change(document):
        document["camera_types"].append({"name": "tele", "resolution": [1920, 1080],
                                         "hfov_deg": 30, "cost": 2.0})
        document["mounts"] = [
            {"kind": "points", "points": [[1, 1, 2.5], [5, 4, 2.0]], "yaw": [0, 90],
             "pitch_deg": [-10, -30], "camera_types": ["tele"]},
            {"kind": "ceiling", "spacing": 2.0, "yaw": 4, "pitch_deg": [-45]},
        ]

    cand = study_from(tmp_path, change).candidates
    points = cand.mount == 0
    assert points.sum() == 2 * 2 * 2  # positions × yaws × pitches, one type
    assert set(cand.type[points]) == {1}
    np.testing.assert_allclose(cand.cost[points], 2.0)
    # order: position, then yaw, then pitch
    np.testing.assert_allclose(np.degrees(cand.yaw[points][:4]), [0, 0, 90, 90], atol=1e-9)
    np.testing.assert_allclose(np.degrees(cand.pitch[points][:4]), [-10, -30, -10, -30])
    ceiling = cand.mount == 1
    # a 2 m grid, half a cell in from the walls (margin = spacing / 2), at wall height − 5 cm
    xy = np.unique(cand.position[ceiling, :2], axis=0)
    np.testing.assert_allclose(xy, [[1, 1], [1, 3], [3, 1], [3, 3], [5, 1], [5, 3]])
    np.testing.assert_allclose(cand.position[ceiling, 2], 2.95)
    assert len(cand.position[ceiling]) == 6 * 4 * 2  # positions × yaws × both types
    np.testing.assert_allclose(np.degrees(cand.pitch[ceiling]), -45)
    # the points mount at (1, 1, 2.5) and a ceiling cell at (1, 1, 2.95) differ in height:
    # different locations
    assert len(np.unique(cand.location)) == 2 + 6


def test_overlapping_regions_do_not_sample_a_spot_twice():
    document = copy.deepcopy(BASE)
    document["environment"]["obstacles"] = []
    document["targets"]["regions"] = [
        {"name": "a", "polygon": [[0, 0], [3, 0], [3, 3], [0, 3]], "density": 4},
        {"name": "b", "polygon": [[2, 1], [5, 1], [5, 4], [2, 4]], "density": 4},
    ]
    targets = Study.from_spec(parse_study(yaml.safe_dump(document), "overlap.yaml")).targets
    xy = targets.positions[:, :2]
    assert len(np.unique(np.round(xy, 9), axis=0)) == len(xy)
    # the overlap [2, 3] × [1, 3] belongs to the first region
    overlap = (xy[:, 0] > 2) & (xy[:, 0] < 3) & (xy[:, 1] > 1) & (xy[:, 1] < 3)
    region_of_position = targets.region[targets.position_offsets[:-1]]
    assert overlap.sum() == 8 and (region_of_position[overlap] == 0).all()


def test_no_wall_mount_in_a_doorway():
    hallway = camplan.load_study(ROOT / "environments" / "hallway.yaml")
    xy = hallway.candidates.position[:, :2]
    for opening in hallway.environment.openings:
        (x0, y0), (_, y1) = opening.coords
        in_door = ((np.abs(xy[:, 0] - x0) < 0.1) & (xy[:, 1] > min(y0, y1))
                   & (xy[:, 1] < max(y0, y1)))
        assert not in_door.any()
    # the 3 m end walls are mostly doorway: their three mount points all fall in the doors
    assert not (np.abs(xy[:, 0]) < 0.1).any() and not (np.abs(xy[:, 0] - 14) < 0.1).any()
    assert len(hallway.candidates) == 200  # 230 before doorways were left out


def test_the_readme_example_loads_and_names_only_shipped_files() -> None:
    """The complete example of README "Study files" is valid, keeps `on:` as a key and names
    only files that `environments/` ships."""
    from camplan.study import Study, parse_study
    from camplan.suspicious import study_warnings

    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Study files"):]
    text = section[section.index("```yaml") + len("```yaml"):section.index("```\n", 8)]
    spec = parse_study(text, "README.md")
    assert spec.mounts[0].on == "boundary"
    for mesh in spec.environment.meshes:
        assert (ROOT / "environments" / mesh.file).is_file(), mesh.file
    for line in text.splitlines():  # the commented-out alternatives name shipped files too
        if "dxf:" in line and ".dxf" in line:
            name = line.split("dxf:")[1].split()[0]
            assert (ROOT / "environments" / name).is_file(), name
    study = Study.from_spec(spec, ROOT / "environments", name="example")
    assert len(study.candidates) > 0 and len(study.targets) > 0
    assert study_warnings(study) == []


def test_requirement_rules_turn_a_duck_typed_matrix_into_a_problem():
    coverage = np.array([[1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 0, 1]], dtype=float)
    densities = sp.csr_matrix(coverage * np.array([30.0, 100.0, 300.0]))
    visibility = SimpleNamespace(
        matrix=densities.astype(np.float32),
        candidates=SimpleNamespace(location=np.array([0, 0, 1]), cost=np.array([1.0, 2.0, 3.0]),
                                   position=np.zeros((3, 3)), yaw=np.zeros(3), pitch=np.zeros(3)),
        targets=SimpleNamespace(weight=np.array([1.0, 2.0, 3.0, 4.0]),
                                position=np.arange(12.0).reshape(4, 3)),
    )
    requirement = SimpleNamespace(k=1, cameras=2, coverage=None, budget=None)
    problem = problem_from_visibility(visibility, requirement)
    assert problem.sense == "fix" and problem.cameras == 2 and problem.k == 1
    np.testing.assert_array_equal(problem.matrix.toarray(), coverage)
    np.testing.assert_array_equal(problem.costs, [1, 2, 3])
    np.testing.assert_array_equal(problem.weights, [1, 2, 3, 4])
    np.testing.assert_array_equal(problem.groups.toarray(), [[1, 1, 0]])
    assert problem.target_positions.shape == (4, 3)

    minimum = problem_from_visibility(visibility, SimpleNamespace(k=1, cameras=None,
                                                                  coverage=0.9, budget=None))
    assert minimum.sense == "min" and minimum.coverage == 0.9
    stricter = problem_from_visibility(visibility, requirement, min_density=50.0)
    np.testing.assert_array_equal(stricter.matrix.toarray()[:, 0], 0)
    partial = problem_from_visibility(visibility, requirement, partial=(50.0, 200.0))
    np.testing.assert_allclose(partial.matrix.toarray()[1], [0.0, 1 / 3, 0.0])
    np.testing.assert_allclose(partial.matrix.toarray()[2], [0.0, 1 / 3, 1.0])
    explicit = problem_from_visibility(visibility, requirement, sense="min")
    assert explicit.sense == "min" and explicit.cameras is None
    capped = problem_from_visibility(visibility, requirement, sense="min", cameras=3)
    assert capped.cameras == 3
    budget = SimpleNamespace(k=2, cameras=None, coverage=None, budget=5.0)
    assert problem_from_visibility(visibility, budget).budget == 5.0
    assert problem_from_visibility(visibility, budget).sense == "fix"
