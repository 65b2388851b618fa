"""Write the bad-input corpus: files/ (studies, placements, matrices, a mesh) and cases.yaml.

Run from the repository root: ``python tests/bad_inputs/make_corpus.py``. Every case names the
command line (``{here}`` is this folder, ``{tmp}`` a fresh folder per case), the exit status
expected and the field its one-line message (or its warning, with ``warn: true``) must name.
The test (tests/test_bad_inputs.py) runs every case through the CLI.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml
from matrix_cases import add_matrix_cases

from camplan.yamlfile import parse_yaml

HERE = Path(__file__).resolve().parent
FILES = HERE / "files"
FILES.mkdir(exist_ok=True)
BASE = parse_yaml((HERE / "tiny.yaml").read_text(), "tiny.yaml")  # keeps `on:` a string
cases: list[dict] = []


def case(name: str, kind: str, args: list[str], field: str, exit: int = 2,
         warn: bool = False) -> None:
    cases.append({"id": name, "kind": kind, "args": args, "exit": exit, "field": field,
                  **({"warn": True} if warn else {})})


def write(name: str, content: str | bytes) -> str:
    path = FILES / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return "{here}/files/" + name


def study_with(changes: dict) -> dict:
    document = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        target = document
        parts = dotted.split(".")
        for part in parts[:-1]:
            target = target[int(part)] if part.isdigit() else target.setdefault(part, {})
        last = parts[-1]
        if value is DELETE:
            del target[int(last) if last.isdigit() else last]
        elif last.isdigit():
            target[int(last)] = value
        else:
            target[last] = value
    return document


DELETE = object()
STUDY = "{here}/tiny.yaml"


def bad_study(name: str, changes: dict, field: str, *, command: str = "validate",
              warn: bool = False) -> None:
    path = write(f"{name}.yaml", yaml.safe_dump(study_with(changes), sort_keys=False))
    args = [command, path] + (["--samples", "200", "--out", "{tmp}/out"]
                              if command == "optimize" else [])
    case(name, "study", args, field, exit=0 if warn else 2, warn=warn)


def raw_study(name: str, content: str | bytes, field: str) -> None:
    case(name, "study", ["validate", write(name + ".yaml", content)], field)


# ------------------------------------------------------------------ studies: raw files
raw_study("garbage_bytes", bytes(range(256)) * 4, "encoding")
raw_study("latin1_text", "name: caf\xe9\n".encode("latin-1"), "encoding")
raw_study("nul_byte", b"name: a\x00b\n", "encoding")
raw_study("empty_file", "", "must be a YAML mapping")
raw_study("a_list", "- 1\n- 2\n", "must be a YAML mapping")
raw_study("a_scalar", "42\n", "must be a YAML mapping")
raw_study("unclosed_bracket", "environment: [unclosed\n", "line")
raw_study("bad_indent", "environment:\n  boundary: 1\n wall_height: 3\n", "line")
raw_study("tab_indent", "environment:\n\tboundary: 1\n", "line")
raw_study("deep_nesting", "a: " + "[" * 1200 + "]" * 1200 + "\n", "YAML")
raw_study("duplicate_top_key", (HERE / "tiny.yaml").read_text() + "name: again\n", "name")
raw_study("duplicate_nested_key", (HERE / "tiny.yaml").read_text().replace(
    "  wall_height: 3.0\n", "  wall_height: 3.0\n  wall_height: 4.0\n"), "wall_height")
raw_study("list_as_key", "? [1, 2]\n: 3\n", "key")
raw_study("python_tag", "name: !!python/object:os.system {}\n", "line")
raw_study("anchor_alias_unknown", "a: &a [1]\nb: *a\n", "environment")
case("study_missing", "path", ["validate", "{here}/files/does_not_exist.yaml"],
     "study file not found")
case("study_is_folder", "path", ["validate", "{here}/files"], "not a regular file")

# ------------------------------------------------------------------ studies: fields
NUMERIC = {
    "environment.wall_height": "environment.wall_height",
    "environment.obstacles.0.height": "environment.obstacles[0].height",
    "targets.height": "targets.height",
    "targets.size": "targets.size",
    "targets.sampling.spacing": "targets.sampling.spacing",
    "mounts.0.spacing": "mounts[0].spacing",
    "mounts.0.height": "mounts[0].height",
    "camera_types.0.hfov_deg": "camera_types[0].hfov_deg",
    "targets.angle_of_view_deg": "targets.angle_of_view_deg",
}
for dotted, field in NUMERIC.items():
    short = dotted.replace(".", "_")
    bad_study(f"{short}_nan", {dotted: float("nan")}, field)
    bad_study(f"{short}_inf", {dotted: float("inf")}, field)
    bad_study(f"{short}_bool", {dotted: True}, field)
    bad_study(f"{short}_text", {dotted: "three"}, field)
    bad_study(f"{short}_negative", {dotted: -1.0}, field)
INTEGER = {"targets.orientations": "targets.orientations", "requirement.k": "requirement.k",
           "requirement.cameras": "requirement.cameras", "mounts.0.yaw": "mounts[0].yaw"}
for dotted, field in INTEGER.items():
    short = dotted.replace(".", "_")
    bad_study(f"{short}_zero", {dotted: 0}, field)
    bad_study(f"{short}_bool", {dotted: False}, field)
    bad_study(f"{short}_fraction", {dotted: 1.5}, field)
bad_study("requirement_coverage_above_one", {"requirement.coverage": 1.5,
                                             "requirement.cameras": DELETE},
          "requirement.coverage")
bad_study("requirement_cameras_and_coverage", {"requirement.coverage": 0.5}, "requirement")
bad_study("boundary_two_points", {"environment.boundary": [[0, 0], [1, 1]]},
          "environment.boundary")
bad_study("boundary_not_numbers", {"environment.boundary": [["a", 0], [1, 0], [1, 1]]},
          "environment.boundary")
bad_study("boundary_nan", {"environment.boundary": [[0, 0], [float("nan"), 0], [1, 1]]},
          "environment.boundary")
bad_study("boundary_self_crossing", {"environment.boundary": [[0, 0], [6, 4], [6, 0],
                                                              [0, 4]]},
          "environment.boundary")
bad_study("obstacle_outside", {"environment.obstacles.0.polygon": [[10, 10], [11, 10],
                                                                   [11, 11]]},
          "environment.obstacles[0]")
bad_study("missing_environment", {"environment": DELETE}, "environment")
bad_study("missing_wall_height", {"environment.wall_height": DELETE},
          "environment.wall_height")
bad_study("missing_targets", {"targets": DELETE}, "targets")
bad_study("missing_camera_types", {"camera_types": DELETE}, "camera_types")
bad_study("empty_camera_types", {"camera_types": []}, "camera_types")
bad_study("empty_mounts", {"mounts": []}, "mounts")
bad_study("unknown_top_field", {"colour": "red"}, "colour")
bad_study("unknown_mount_field", {"mounts.0.elevation": 3}, "mounts[0].elevation")
bad_study("mount_kind_unknown", {"mounts.0.kind": "floor"}, "mounts[0].kind")
bad_study("mount_on_unknown", {"mounts.0.on": "roof"}, "mounts[0].on")
bad_study("mount_unknown_type", {"mounts.0.camera_types": ["nope"]},
          "mounts[0].camera_types")
bad_study("pitch_beyond_90", {"mounts.0.pitch_deg": [120]}, "mounts[0].pitch_deg")
bad_study("pitch_nan", {"mounts.0.pitch_deg": [float("nan")]}, "mounts[0].pitch_deg")
bad_study("yaw_list_empty", {"mounts.0.yaw": []}, "mounts[0].yaw")
bad_study("yaw_list_bools", {"mounts.0.yaw": [True, False]}, "mounts[0].yaw")
bad_study("resolution_zero", {"camera_types.0.resolution": [0, 960]}, "camera_types[0]")
bad_study("resolution_bool", {"camera_types.0.resolution": [True, 960]},
          "camera_types[0].resolution")
bad_study("hfov_180", {"camera_types.0.hfov_deg": 180}, "camera_types[0].hfov_deg")
bad_study("depth_of_field_reversed", {"camera_types.0.depth_of_field": [5, 1]},
          "camera_types[0]")
bad_study("depth_of_field_nan", {"camera_types.0.depth_of_field": [float("nan"), 5]},
          "camera_types[0].depth_of_field")
bad_study("duplicate_camera_type_names", {"camera_types": [BASE["camera_types"][0]] * 2},
          "camera_types")
bad_study("sampling_method_unknown", {"targets.sampling.method": "hex"},
          "targets.sampling.method")
bad_study("sampling_random_no_count", {"targets.sampling": {"method": "random"}},
          "targets.sampling")
bad_study("sampling_count_bool", {"targets.sampling": {"method": "random", "count": True}},
          "targets.sampling.count")
bad_study("dori_unknown", {"targets.dori": "spot"}, "targets.dori")
bad_study("two_thresholds", {"targets.dori": "detect", "targets.min_pixels": 5}, "targets")
bad_study("occlusion_beta_m_smaller", {"targets.occlusion": {"beta_deg": 30,
                                                            "beta_m_deg": 20}},
          "targets.occlusion")
bad_study("region_two_points", {"targets.regions": [{"polygon": [[0, 0], [1, 1]]}]},
          "targets.regions[0]")
bad_study("region_density_nan", {"targets.regions": [
    {"polygon": [[0, 0], [1, 0], [1, 1]], "density": float("nan")}]},
    "targets.regions[0].density")
bad_study("mesh_missing_file", {"environment.meshes": [{"file": "nope.obj"}]},
          "environment.meshes[0].file")
bad_study("mesh_scale_zero", {"environment.meshes": [{"file": "x.obj", "scale": 0}]},
          "environment.meshes[0].scale")
bad_study("points_mount_outside_only", {"mounts": [{"kind": "points",
                                                    "points": [[50, 50, 2]]}]}, "mounts")
bad_study("traffic_without_grid", {"targets.sampling": {"method": "random", "count": 10},
                                   "targets.traffic": {"move": 0.5}}, "targets")
# sizes: refused before anything is generated, naming what helps
bad_study("size_spacing_1e-4", {"targets.sampling.spacing": 1e-4}, "size")
bad_study("size_spacing_0_001", {"targets.sampling.spacing": 0.001,
                                  "mounts.0.spacing": 0.01}, "size")
ROOM10 = (HERE.parents[1] / "environments" / "room10.yaml").read_text()
assert "spacing: 1.0}" in ROOM10
raw_study("size_room10_spacing_0_01", ROOM10.replace("spacing: 1.0}", "spacing: 0.01}"), "size")
bad_study("size_orientations_1e8", {"targets.orientations": 100_000_000}, "size")
bad_study("size_yaws_1e7", {"mounts.0.yaw": 10_000_000, "targets.sampling.spacing": 0.05},
          "size")
bad_study("size_room_1e12", {"environment.boundary": [[0, 0], [1e12, 0], [1e12, 1e12],
                                                      [0, 1e12]]}, "size")
bad_study("size_spacing_1e-4_optimize", {"targets.sampling.spacing": 1e-4}, "size",
          command="optimize")
bad_study("size_mount_spacing_tiny", {"mounts.0.spacing": 1e-6}, "size")
# defensible but suspicious: exit 0 with a warning naming the field
bad_study("warn_region_outside", {"targets.regions": [
    {"polygon": [[20, 20], [21, 20], [21, 21]]}]}, "targets.regions[0]", warn=True)
bad_study("warn_region_partly_outside", {"targets.regions": [
    {"polygon": [[5, 3], [8, 3], [8, 6]]}]}, "targets.regions[0]", warn=True)
bad_study("warn_targets_above_walls", {"targets.height": 3.5}, "targets.height", warn=True)
bad_study("warn_k_above_cameras", {"requirement.k": 3}, "requirement.k", warn=True)
bad_study("warn_points_outside", {"mounts": [BASE["mounts"][0], {
    "kind": "points", "points": [[50, 50, 2], [1, 1, 2]], "yaw": [0]}]},
    "mounts[1].points", warn=True)
bad_study("warn_mount_above_walls", {"mounts": [BASE["mounts"][0], {
    "kind": "wall", "height": 3.5, "spacing": 2.0}]}, "mounts[1].height", warn=True)
write("cube.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
bad_study("warn_mesh_outside", {"environment.meshes": [{"file": "cube.obj",
                                                        "translate": [40, 40, 0]}]},
          "environment.meshes[0]", warn=True)
bad_study("warn_mesh_above", {"environment.meshes": [{"file": "cube.obj",
                                                      "translate": [1, 1, 10]}]},
          "environment.meshes[0]", warn=True)
write("nan_vertex.obj",
      "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
bad_study("mesh_nan_vertex", {"environment.meshes": [{"file": "nan_vertex.obj"}]},
          "environment.meshes[0].file")
# the README's key `on:` is read as the string "on"
bad_study("on_key_is_a_string", {"mounts.0.on": "everywhere"}, "mounts[0].on")

# ------------------------------------------------------------------ placements
PLACEMENT = {"study": "tiny", "cameras": [
    {"candidate": 0, "type": "standard", "position": [1.0, 0.05, 2.5], "yaw_deg": 33.75,
     "pitch_deg": 0.0}]}
HAND = {"type": "standard", "position": [3.0, 1.0, 2.0], "yaw_deg": 90, "pitch_deg": 0}


def placement(name: str, document: object | bytes | str, field: str,
              warn: bool = False) -> None:
    if isinstance(document, bytes | str):
        path = write(f"{name}.yaml", document)
    else:
        path = write(f"{name}.yaml", yaml.safe_dump(document, sort_keys=False))
    case(name, "placement", ["evaluate", STUDY, path, "--samples", "200", "--out",
                             "{tmp}/out"], field, exit=0 if warn else 2, warn=warn)


def cameras(*items: dict, study: str = "tiny") -> dict:
    return {"study": study, "cameras": list(items)}


placement("placement_garbage_bytes", bytes(range(255, 0, -1)) * 3, "encoding")
placement("placement_invalid_yaml", "cameras: [\n", "line")
placement("placement_not_a_mapping", "- 1\n", "cameras")
placement("placement_no_cameras", {"study": "tiny"}, "cameras")
placement("placement_cameras_empty", cameras(), "cameras")
placement("placement_cameras_a_string", {"cameras": "all"}, "cameras")
placement("placement_camera_a_number", cameras(5), "cameras[0]")
placement("placement_candidate_true", cameras({"candidate": True}), "cameras[0].candidate")
placement("placement_candidate_negative", cameras({"candidate": -1}),
          "cameras[0].candidate")
placement("placement_candidate_too_big", cameras({"candidate": 10**9}),
          "cameras[0].candidate")
placement("placement_candidate_text", cameras({"candidate": "3"}), "cameras[0].candidate")
placement("placement_candidate_float", cameras({"candidate": 1.0}), "cameras[0].candidate")
placement("placement_candidate_position_mismatch", cameras(
    {"candidate": 0, "position": [9, 9, 9]}), "cameras[0].position")
placement("placement_unknown_key", cameras({"candidate": 0, "yaw": 3}), "cameras[0].yaw")
placement("placement_duplicate_key", "cameras:\n  - {candidate: 0, candidate: 1}\n",
          "candidate")
placement("placement_hand_missing_yaw", cameras({"type": "standard",
                                                 "position": [1, 1, 2]}), "cameras[0]")
placement("placement_hand_unknown_type", cameras({**HAND, "type": "zoom"}),
          "cameras[0].type")
placement("placement_hand_type_list", cameras({**HAND, "type": ["standard"]}),
          "cameras[0].type")
placement("placement_hand_position_nan", cameras({**HAND, "position": [float("nan"), 1, 2]}),
          "cameras[0].position")
placement("placement_hand_position_two", cameras({**HAND, "position": [1, 2]}),
          "cameras[0].position")
placement("placement_hand_position_text", cameras({**HAND, "position": ["1", "1", "2"]}),
          "cameras[0].position")
placement("placement_hand_position_bools", cameras({**HAND, "position": [True, 1, 2]}),
          "cameras[0].position")
placement("placement_hand_yaw_text", cameras({**HAND, "yaw_deg": "east"}),
          "cameras[0].yaw_deg")
placement("placement_hand_yaw_inf", cameras({**HAND, "yaw_deg": float("inf")}),
          "cameras[0].yaw_deg")
placement("placement_hand_pitch_nan", cameras({**HAND, "pitch_deg": float("nan")}),
          "cameras[0].pitch_deg")
placement("warn_placement_other_study", cameras({"candidate": 0}, study="room10"), "study",
          warn=True)
placement("warn_placement_duplicates", cameras(*[{"candidate": 0}] * 8),
          "cameras[1].candidate", warn=True)
placement("warn_placement_yaw_contradicts", cameras({"candidate": 0, "yaw_deg": 200}),
          "cameras[0].yaw_deg", warn=True)
placement("warn_placement_type_contradicts", cameras({"candidate": 0, "type": "tele"}),
          "cameras[0].type", warn=True)
placement("warn_placement_outside_room", cameras({**HAND, "position": [20, 20, 2]}),
          "cameras[0].position", warn=True)
placement("warn_placement_inside_pillar", cameras({**HAND, "position": [3, 2, 1.5]}),
          "cameras[0].position", warn=True)
placement("warn_placement_above_walls", cameras({**HAND, "position": [3, 1, 5]}),
          "cameras[0].position", warn=True)
placement("warn_placement_facing_wall", cameras({**HAND, "position": [3, 0.1, 2],
                                                 "yaw_deg": -90}), "cameras[0]", warn=True)
placement("warn_placement_pitch_500", cameras({**HAND, "pitch_deg": 500}),
          "cameras[0].pitch_deg", warn=True)
case("placement_missing", "path", ["evaluate", STUDY, "{here}/files/none.yaml"],
     "placement file not found")
case("render_bad_placement", "placement", ["render", STUDY, "{here}/files/"
                                           "placement_candidate_true.yaml", "--out",
                                           "{tmp}/s.glb"], "cameras[0].candidate")

# ------------------------------------------------------------------ options
OPT = ["optimize", STUDY, "--samples", "200", "--out", "{tmp}/out"]
for name, extra, field in [
    ("cameras_zero", ["--cameras", "0"], "--cameras"),
    ("cameras_negative", ["--cameras", "-1"], "--cameras"),
    ("cameras_text", ["--cameras", "two"], "--cameras"),
    ("k_zero", ["--k", "0"], "--k"),
    ("k_negative", ["--k", "-2"], "--k"),
    ("time_limit_negative", ["--time-limit", "-1"], "--time-limit"),
    ("time_limit_zero", ["--time-limit", "0"], "--time-limit"),
    ("time_limit_nan", ["--time-limit", "nan"], "--time-limit"),
    ("time_limit_inf", ["--time-limit", "inf"], "--time-limit"),
    ("seed_negative", ["--seed", "-1"], "--seed"),
    ("seed_text", ["--seed", "x"], "--seed"),
    ("samples_zero", ["--samples", "0"], "--samples"),
    ("samples_negative", ["--samples", "-5"], "--samples"),
    ("samples_1e10", ["--samples", "10000000000"], "--samples"),
    ("coverage_zero", ["--coverage", "0", "--cameras", "1"], "--coverage"),
    ("coverage_above_one", ["--coverage", "1.5"], "--coverage"),
    ("coverage_nan", ["--coverage", "nan"], "--coverage"),
    ("cameras_and_coverage", ["--cameras", "2", "--coverage", "0.5"], "--cameras"),
    ("solver_unknown", ["--solver", "magic"], "--solver"),
    ("bound_unknown", ["--bound", "qp"], "--bound"),
    ("max_pairs_zero", ["--max-pairs", "0"], "--max-pairs"),
    ("max_pairs_nan", ["--max-pairs", "nan"], "--max-pairs"),
    ("max_memory_garbage", ["--max-memory", "4Q"], "--max-memory"),
    ("max_memory_negative", ["--max-memory", "-1G"], "--max-memory"),
    ("max_pairs_too_small_for_study", ["--max-pairs", "10"], "size"),
    ("unknown_option", ["--colour", "red"], "--colour"),
]:
    case(f"option_{name}", "option", [*OPT, *extra], field)
case("option_k_above_cameras", "option", [*OPT, "--cameras", "1", "--k", "2"], "--k",
     exit=0, warn=True)
case("option_samples_1e10_evaluate", "option", ["evaluate", STUDY, "{here}/files/"
                                                "warn_placement_yaw_contradicts.yaml",
                                                "--samples", "10000000000"], "--samples")
case("option_evaluate_k_zero", "option", ["evaluate", STUDY, "{here}/files/"
                                          "warn_placement_yaw_contradicts.yaml", "--k", "0"],
     "--k")
case("option_evaluate_k_above_cameras", "option", [
    "evaluate", STUDY, "{here}/files/warn_placement_yaw_contradicts.yaml", "--samples", "200",
    "--k", "3"], "--k", exit=0, warn=True)
case("option_compare_solvers_unknown", "option", ["compare", STUDY, "--solvers",
                                                  "greedy,magic", "--out", "{tmp}/c"],
     "--solvers")
case("option_compare_solvers_empty", "option", ["compare", STUDY, "--solvers", ",",
                                                "--out", "{tmp}/c"], "--solvers")
case("option_compare_repeats_zero", "option", ["compare", STUDY, "--repeats", "0",
                                               "--out", "{tmp}/c"], "--repeats")
case("option_render_frustum_nan", "option", ["render", STUDY, "{here}/files/"
                                             "warn_placement_yaw_contradicts.yaml",
                                             "--frustum-depth", "nan", "--out",
                                             "{tmp}/s.glb"], "--frustum-depth")
case("option_render_frustum_negative", "option", ["render", STUDY, "{here}/files/"
                                                  "warn_placement_yaw_contradicts.yaml",
                                                  "--frustum-depth", "-1", "--out",
                                                  "{tmp}/s.glb"], "--frustum-depth")
case("option_visibility_backend_unknown", "option", ["visibility", STUDY, "--backend",
                                                     "raytracer"], "--backend")
case("option_unknown_command", "option", ["place", STUDY], "COMMAND")
case("option_missing_study", "option", ["optimize"], "STUDY")
case("option_missing_placement", "option", ["evaluate", STUDY], "PLACEMENT")

# ------------------------------------------------------------------ output paths
write("a_file.txt", "not a folder\n")
for name, out, field in [
    ("out_is_a_file", "{here}/files/a_file.txt", "is a file"),
    ("out_under_a_file", "{here}/files/a_file.txt/sub", "is a file"),
    ("out_in_proc", "/proc/camplan-results", "--out"),
    ("out_under_dev_null", "/dev/null/results", "--out"),
    ("out_holds_other_files", "{here}", "not a result of this command"),
    ("out_is_the_current_folder", ".", "current folder"),
    ("out_is_the_root", "/", "current folder or one above"),
]:
    case(f"path_{name}", "path", ["optimize", STUDY, "--samples", "200", "--out", out],
         field)
    case(f"path_evaluate_{name}", "path", ["evaluate", STUDY, "{here}/files/"
                                           "warn_placement_yaw_contradicts.yaml",
                                           "--out", out], field)
case("path_compare_out_is_a_file", "path", ["compare", STUDY, "--out",
                                            "{here}/files/a_file.txt"], "is a file")
case("path_save_wrong_suffix", "path", ["visibility", STUDY, "--save", "{tmp}/m.txt"],
     "--save")
case("path_save_is_folder", "path", ["visibility", STUDY, "--save", "{here}/files"],
     "--save")
case("path_save_under_file", "path", ["visibility", STUDY, "--save",
                                      "{here}/files/a_file.txt/m.npz"], "--save")
case("path_plot_wrong_suffix", "path", ["visibility", STUDY, "--plot", "{tmp}/m.jpg"],
     "--plot")
case("path_render_wrong_suffix", "path", ["render", STUDY, "{here}/files/"
                                          "warn_placement_yaw_contradicts.yaml", "--out",
                                          "{tmp}/scene.obj"], "--out")
case("path_render_under_file", "path", ["render", STUDY, "{here}/files/"
                                        "warn_placement_yaw_contradicts.yaml", "--out",
                                        "{here}/files/a_file.txt/s.glb"], "--out")


# ------------------------------------------------------------------ matrix files
add_matrix_cases(case, FILES, HERE / "tiny.yaml", STUDY, DELETE)

(HERE / "cases.yaml").write_text(
    "# generated by make_corpus.py — the bad-input corpus, one case per entry\n"
    + yaml.safe_dump(cases, sort_keys=False, width=100))
print(len(cases), "cases")
