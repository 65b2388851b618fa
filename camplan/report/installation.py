"""The installation report: what an integrator takes to site, as one HTML page and its PDF.

Contents: a cover with the η map (Monte Carlo; missed areas hatched by reason) and one
legend of the cameras; the DORI map with the share of the floor at each level; one section
per camera (position, mount height, yaw/tilt, type and lens, what it covers, its ray-cast
view); the bill of materials (count and cost per camera type); bandwidth and storage per
camera and in total (:mod:`camplan.report.bitrate`). Images are embedded, so the HTML is one
self-contained file; the PDF is that HTML printed by headless Chromium.
"""

from __future__ import annotations

import base64
import html
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from string import Template

import numpy as np

from camplan.atomic import atomic_path, write_text
from camplan.report.bitrate import StreamBudget, stream_budget
from camplan.report.dori import DoriMap, dori_map, required_density
from camplan.report.placement import Placement
from camplan.report.plots import OcclusionReasons, occlusion_reasons
from camplan.study import Study

TEMPLATE = Path(__file__).with_name("templates") / "installation.html"
#: Width in pixels of each camera's rendered view in the report.
VIEW_WIDTH = 480
#: Chromium flags for printing without a profile, network or GPU.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-pdf-header-footer")


@dataclass
class InstallationReport:
    """Everything the report shows, computed once. Per camera (m,): ``sees`` the share of the
    study's target samples it sees, ``coverage_m2`` its footprint on the target plane,
    ``views`` the PNG of its view; plus the DORI map, the missed-area reasons, the Monte-Carlo
    estimate, the stream budget and the plan shapes used by the exports."""

    study: Study
    placement: Placement
    header: dict
    dori: DoriMap
    reasons: OcclusionReasons
    estimate: object
    budget: StreamBudget
    required_density: float
    sees: np.ndarray
    footprints: list
    wedges: list
    ranges: np.ndarray
    views: list[Path]
    figures: dict[str, Path]


def prepare(study: Study, placement: Placement, header: dict, work: Path,
            samples: int = 20_000, seed: int = 0, cell: float | None = None
            ) -> InstallationReport:
    """Compute the report's content; figures and views go to ``work`` (a folder)."""
    import matplotlib

    matplotlib.use("Agg")
    from camplan.evaluation import monte_carlo
    from camplan.report.exports import view_wedges
    from camplan.report.plots import camera_footprints
    from camplan.report.views import range_at, write_views
    from camplan.visibility import visibility_matrix

    cameras, options, k = placement.cameras, study.spec.report, study.requirement.k
    spacing = study.spec.targets.sampling.spacing or 1.0
    cell = cell or min(0.25, spacing / 2)
    density = required_density(study)
    dori = dori_map(study.environment, cameras, study.targets, k=k, cell=cell,
                    edition=options.dori_edition)
    reasons = occlusion_reasons(study.environment, cameras, dori, density)
    estimate = monte_carlo(study, cameras, samples=samples, seed=seed, k=k, map_cell=cell * 2,
                           progress=False)
    matrix = visibility_matrix(study.environment, cameras, study.targets, values="density",
                               progress=False).matrix.tocsc()
    sees = np.diff(matrix.indptr) / max(len(study.targets), 1)
    footprints = camera_footprints(study.environment, cameras, study.targets)
    diagonal = float(np.hypot(*np.ptp(np.asarray(study.environment.boundary.exterior.coords),
                                      axis=0)))
    ranges = np.array([min(range_at(cameras, i, density), diagonal) for i in range(len(cameras))])
    wedges = view_wedges(study.environment, cameras, ranges)
    views = write_views(study, cameras, work, matrix, VIEW_WIDTH, options.dori_edition)
    report = InstallationReport(study, placement, header, dori, reasons, estimate,
                                stream_budget(cameras, options), density, sees, footprints,
                                wedges, ranges, views, {})
    report.figures = _figures(report, work)
    return report


def _figures(report: InstallationReport, work: Path) -> dict[str, Path]:
    import matplotlib.pyplot as plt

    from camplan.report.plots import plot_dori, plot_placement

    study, cameras = report.study, report.placement.cameras
    xmin, ymin, xmax, ymax = study.environment.bounds
    height = min(max(7.0 * (ymax - ymin) / max(xmax - xmin, 1e-9), 3.5), 8.0) + 0.8
    figures = {}
    figure, ax = plt.subplots(figsize=(11, height))
    plot_placement(study.environment, cameras, study.targets, report.estimate.map, ax=ax,
                   footprints=report.footprints, legend=True, reasons=report.reasons,
                   title=f"{study.name}: η map (Monte Carlo, k = {report.dori.k}) — "
                         f"{report.estimate}")
    figures["cover"] = _save(figure, work / "cover_map.png")
    figure, ax = plt.subplots(figsize=(11, height))
    plot_dori(report.dori, study.environment, cameras, ax=ax,
              title=f"{study.name}: level reached by {report.dori.k} camera(s)")
    figures["dori"] = _save(figure, work / "dori_map.png")
    return figures


def _save(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    with atomic_path(path) as temporary:  # "tight" keeps legends outside the axes
        figure.savefig(temporary, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return path


# ------------------------------------------------------------------------------ HTML
def _image(path: Path, alt: str, cls: str = "") -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img class="{cls}" alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _table(header: list[str], rows: list[list], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _number(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _lens(study: Study, type_index: int) -> tuple[str, str]:
    """(type and lens text, sensor text) of a camera type, from the study's spec."""
    spec = study.spec.camera_types[type_index]
    kind = study.camera_types[type_index]
    fov = f"{np.degrees(kind.hfov):.1f}° × {np.degrees(kind.vfov):.1f}°"
    lens = f"{spec.focal_length_mm:g} mm, {fov}" if spec.focal_length_mm else fov
    sensor = f"{kind.width} × {kind.height} px"
    if spec.catalogue:
        from camplan.cameras.catalogue import catalogue

        entry = catalogue()[spec.catalogue]
        sensor += f", {entry['sensor']} sensor ({spec.catalogue})"
    return lens, sensor


def bill_of_materials(report: InstallationReport) -> list[list]:
    """Rows (type, lens, count, unit cost, total cost) and a total row."""
    cameras, study = report.placement.cameras, report.study
    rows, total = [], 0.0
    for index, kind in enumerate(study.camera_types):
        count = int(np.sum(cameras.type == index))
        if count:
            rows.append([kind.name, _lens(study, index)[0], count, f"{kind.cost:g}",
                         f"{count * kind.cost:g}"])
            total += count * kind.cost
    rows.append(["total", "", len(cameras), "", f"{total:g}"])
    return rows


def _camera_section(report: InstallationReport, index: int) -> str:
    cameras, study, scale = report.placement.cameras, report.study, report.dori.scale
    from camplan.report.views import range_at

    x, y, z = cameras.position[index]
    lens, sensor = _lens(study, int(cameras.type[index]))
    candidate = int(report.placement.candidate[index])
    limit = float(cameras.d_max[index])
    ranges = ", ".join(f"{name} {range_at(cameras, index, d):.1f} m"
                       + (" (lens d_max)" if range_at(cameras, index, d) >= limit else "")
                       for name, d in zip(scale.names, scale.densities, strict=True))
    area = float(report.footprints[index].area)
    alone = np.zeros(len(report.dori.grid.xy))  # this camera's best density per floor cell
    np.maximum.at(alone, report.dori.samples.position_index,
                  report.dori.sample_density[:, index])
    share = float(np.mean(alone >= report.required_density))
    rows = [["position (x, y)", f"{x:.2f} m, {y:.2f} m"], ["mount height", f"{z:.2f} m"],
            ["yaw (from +x, ccw)", f"{np.degrees(cameras.yaw[index]):.1f}°"],
            ["tilt (negative: down)", f"{np.degrees(cameras.pitch[index]):.1f}°"],
            ["type", cameras.camera_types[cameras.type[index]].name], ["lens", lens],
            ["sensor", sensor], ["candidate", "—" if candidate < 0 else candidate],
            ["target samples seen", f"{report.sees[index]:.1%}"],
            ["footprint on target plane", f"{area:.1f} m²"],
            [f"floor at ≥ {report.required_density:g} px/m by it", f"{share:.1%}"],
            ["frontal range per level", ranges]]
    table = "<table><tbody>" + "".join(
        f"<tr><th>{html.escape(a)}</th><td>{html.escape(str(b))}</td></tr>" for a, b in rows
    ) + "</tbody></table>"
    return (f'<section class="camera"><h3>Camera {index + 1}</h3><div class="grid">{table}'
            f'{_image(report.views[index], f"view of camera {index + 1}")}</div></section>')


def render_html(report: InstallationReport) -> str:
    """The report as one self-contained HTML page."""
    study, cameras, budget = report.study, report.placement.cameras, report.budget
    dori, estimate, header = report.dori, report.estimate, report.header
    esc = html.escape
    solver = ", ".join(f"{key} {_number(header[key])}" for key in ("solver", "status",
                                                                   "objective", "bound")
                       if header.get(key) is not None)
    low, high = estimate.ci
    cover = [f"<h1>Installation report — {esc(study.name)}</h1>",
             f"<p>{esc(study.spec.description or '')}</p>",
             _table(["quantity", "value"], [
                 ["cameras", len(cameras)],
                 ["total cost (cost units)", bill_of_materials(report)[-1][-1]],
                 ["placement", f"{header.get('file', '')} ({solver})" if solver
                  else header.get("file", "")],
                 [f"η, seen by ≥ {dori.k} cameras (Monte Carlo)",
                  f"{estimate.eta:.4f} (95 % CI {low:.4f}–{high:.4f}, {estimate.samples:,} "
                  f"samples, seed {estimate.seed})"],
                 ["required pixel density", f"{report.required_density:g} px/m"],
                 [f"floor at ≥ required density by {dori.k} cameras",
                  f"{np.mean(dori.density >= report.required_density):.1%}"],
                 ["total bandwidth", f"{budget.total_mbit_s:.1f} Mbit/s"],
                 ["total storage", f"{budget.total_storage_tb:.2f} TB "
                                   f"({budget.retention_days:g} days)"]]),
             _image(report.figures["cover"], "placement map", "map"),
             '<p class="note">Heat: η per cell (share of random targets — position, facing — '
             f'seen by ≥ {dori.k} cameras). Hatched: cells where at least half the target '
             'samples are missed, by the commonest reason among the cameras that frame the '
             'spot: obstacle / furniture / wall (the line of sight ends there), angle (the '
             'target faces away), resolution (too few pixels), out of view.</p>']
    fractions = [[label, f"{share:.1%}"] for label, share
                 in zip(dori.scale.labels, dori.fractions, strict=True)][::-1]
    dori_part = [f'<h2 class="page">DORI zones ({esc(dori.scale.title)})</h2>',
                 _image(report.figures["dori"], "DORI map", "map"),
                 _table(["level reached by k = " + str(dori.k) + " cameras", "share of floor"],
                        fractions),
                 f'<p class="note">Per {dori.grid.x_edges[1] - dori.grid.x_edges[0]:g} m cell '
                 'of free floor, a target of the study\'s size at the target height, facing '
                 'each of the study\'s orientations: the k-th highest pixel density among the '
                 'cameras (same visibility model and ray casting as the optimization); a '
                 'cell\'s level is that of its best orientation.</p>']
    camera_part = ['<h2 class="page">Cameras</h2>',
                   *(_camera_section(report, i) for i in range(len(cameras)))]
    stream_rows = [[i + 1, cameras.camera_types[cameras.type[i]].name,
                    f"{int(cameras.width[i])} × {int(cameras.height[i])}",
                    f"{budget.mbit_s[i]:.2f}", f"{budget.storage_tb[i]:.3f}"]
                   for i in range(len(cameras))]
    stream_rows.append(["total", "", "", f"{budget.total_mbit_s:.2f}",
                        f"{budget.total_storage_tb:.3f}"])
    options = study.spec.report
    lists = ['<h2 class="page">Bill of materials</h2>',
             _table(["type", "lens", "count", "unit cost", "cost"], bill_of_materials(report)),
             '<p class="note">Costs are the study\'s (or the catalogue\'s placeholder) cost '
             'units; mounts, cabling and the recorder are not included.</p>',
             "<h2>Bandwidth and storage</h2>",
             _table(["camera", "type", "resolution", "Mbit/s", "TB"], stream_rows),
             f'<p class="note">Model: width × height × {budget.fps:g} fps × '
             f'{budget.bits_per_pixel:g} bits/pixel ({esc(budget.codec)}'
             f'{", study override" if options.bits_per_pixel else ", rule of thumb"}); '
             f'{esc(options.recording)} recording (duty {budget.duty:g}), retention '
             f'{budget.retention_days:g} days; 1 TB = 10^12 bytes. Real bitrates vary 2–3× '
             'with scene activity, night noise and encoder settings.</p>']
    body = "\n".join([*cover, *dori_part, *camera_part, *lists])
    return Template(TEMPLATE.read_text()).substitute(
        title=esc(f"camplan — installation report — {study.name}"), body=body)


def write_html(report: InstallationReport, path: str | Path) -> Path:
    return write_text(path, render_html(report))


# ------------------------------------------------------------------------------ PDF
def find_chromium() -> str | None:
    """The system Chromium (``CAMPLAN_CHROMIUM``, else chromium / chromium-browser on PATH)."""
    for name in (os.environ.get("CAMPLAN_CHROMIUM"), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def print_pdf(html_path: str | Path, pdf_path: str | Path, chromium: str | None = None,
              timeout: float = 180.0) -> Path:
    """Print ``html_path`` to ``pdf_path`` with headless Chromium (atomically)."""
    chromium = chromium or find_chromium()
    if chromium is None:
        raise RuntimeError("headless Chromium not found (install chromium or set "
                           "CAMPLAN_CHROMIUM)")
    url = Path(html_path).resolve().as_uri()
    with tempfile.TemporaryDirectory(prefix="camplan-chromium-") as profile, \
            atomic_path(pdf_path) as temporary:
        done = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                               f"--print-to-pdf={temporary}", url],
                              capture_output=True, text=True, timeout=timeout, check=False)
        if done.returncode != 0 or temporary.stat().st_size == 0:
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"chromium failed to print ({done.returncode}): {last}")
    return Path(pdf_path)
