"""Make the installation reports shown in the README: optimize room10 and office_mesh with
`camplan optimize` (bip, seed 0, a short time limit), print each placement's report to
docs/report_<study>.pdf with `camplan report --pdf`, and render its pages to
docs/report_<study>-<page>.png with pdftoppm (poppler-utils).

    PYTHONPATH=$PWD python docs/make_reports.py [--time-limit 20]

The optimizer's placement is kept as docs/report_<study>_placement.yaml, so the report can be
re-made from it exactly; a rerun of the optimizer under a time limit may choose another
placement on a faster or slower machine (the limit, not the seed, decides where BIP stops).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
STUDIES = ("room10", "office_mesh")


def camplan(*arguments: str) -> None:
    command = [sys.executable, "-m", "camplan.cli", *arguments]
    print("$ camplan", " ".join(arguments), flush=True)
    subprocess.run(command, check=True, cwd=ROOT)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--dpi", type=int, default=60, help="page images, dots per inch")
    options = parser.parse_args()
    if shutil.which("pdftoppm") is None:
        sys.exit("make_reports: pdftoppm not found (apt-get install -y poppler-utils)")
    for name in STUDIES:
        study = ROOT / "environments" / f"{name}.yaml"
        with tempfile.TemporaryDirectory() as work:
            camplan("optimize", str(study), "--solver", "bip", "--seed", "0", "--time-limit",
                    str(options.time_limit), "--samples", "20000", "--out", work)
            summary = json.loads((Path(work) / "summary.json").read_text())
            placement = DOCS / f"report_{name}_placement.yaml"
            shutil.copyfile(Path(work) / "placement.yaml", placement)
        pdf = DOCS / f"report_{name}.pdf"
        camplan("report", str(study), str(placement), "--out",
                str(Path(tempfile.gettempdir()) / f"camplan_report_{name}.html"),
                "--pdf", str(pdf), "--samples", "50000", "--seed", "0")
        for old in DOCS.glob(f"report_{name}-*.png"):
            old.unlink()
        subprocess.run(["pdftoppm", "-png", "-r", str(options.dpi), str(pdf),
                        str(DOCS / f"report_{name}")], check=True)
        pages = sorted(DOCS.glob(f"report_{name}-*.png"))
        print(f"{name}: {summary['status']}, {summary['cameras']} cameras, objective "
              f"{summary['objective']}, gap {summary['gap']}, η {summary['eta']:.4f}; "
              f"{len(pages)} pages; load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
