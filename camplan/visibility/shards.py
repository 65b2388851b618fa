"""Out-of-core visibility matrices: one sparse block per tile in a directory, read lazily.

On-disk format (a directory, version 1)::

    manifest.json        {"format": "camplan-visibility-shards", "version": 1,
                          "shape": [M, N], "values": "binary" | "density",
                          "stats": {...BuildStats...},
                          "shards": [{"file", "cam_lo", "cam_hi", "pos_lo", "pos_hi", "nnz"}]}
    axes.npz             the candidates and target samples (as VisibilityMatrix.save writes
                         them, with an empty matrix)
    shard-XXXXXX.npz     rows (int32, target-sample index), cols (int32, candidate index),
                         data (float32; absent for binary) of one tile, sorted by
                         (candidate, target sample)

A worker holds one tile's block at a time, so its memory is O(nnz of one shard); the client
keeps only the manifest. :meth:`ShardedMatrix.to_visibility` assembles the in-memory CSR
(O(nnz)); :meth:`ShardedMatrix.times_seen` streams the shards, and ``study.problem(sharded)``
(`camplan.study.problem_from_visibility`) gives a problem that reads them one at a
time (`camplan.problems.columns`), which greedy, stochastic-greedy and randgreedi solve.
Shards are written atomically, the manifest last, so a directory with a manifest is complete.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from camplan.atomic import atomic_path, write_text
from camplan.cameras import CandidateTable
from camplan.targets import TargetSamples
from camplan.visibility.assembly import assemble
from camplan.visibility.matrix import BuildStats, VisibilityMatrix, matrix_summary
from camplan.visibility.tiles import BuildContext, Tile, TileResult, run_tile

FORMAT = "camplan-visibility-shards"
VERSION = 1


def shard_name(index: int) -> str:
    return f"shard-{index:06d}.npz"


def write_tile(context: BuildContext, directory: Path, index: int, tile: Tile) -> TileResult:
    """Run one tile and write its block to ``directory``; the result keeps only counts."""
    result = run_tile(context, tile)
    arrays = {"rows": result.rows, "cols": result.cols}
    if result.data is not None:
        arrays["data"] = result.data
    with atomic_path(directory / shard_name(index)) as temporary, open(temporary, "wb") as f:
        np.savez(f, **arrays)
    result.rows = result.cols = result.data = None
    return result


def shard_files(directory: Path) -> frozenset[str]:
    """The file names of the complete shard folder at ``directory`` (its manifest, axes and
    every shard it lists), or none when it holds no readable camplan manifest: what a new
    build into ``directory`` may replace."""
    try:
        files = ShardedMatrix(directory).files
    except (OSError, ValueError):
        return frozenset()
    return frozenset({"manifest.json", "axes.npz", *files})


def write_manifest(directory: Path, candidates: CandidateTable, targets: TargetSamples,
                   values: str, tiles: list[Tile], nnz: list[int],
                   stats: BuildStats) -> ShardedMatrix:
    """Write ``axes.npz`` and ``manifest.json`` (last) for shards already on disk."""
    shape = (len(targets), len(candidates))
    VisibilityMatrix(sp.csr_matrix(shape, dtype=np.float32), candidates, targets).save(
        directory / "axes.npz")
    manifest = {"format": FORMAT, "version": VERSION, "shape": list(shape), "values": values,
                "stats": asdict(stats),
                "shards": [{"file": shard_name(i), **asdict(tile), "nnz": int(count)}
                           for i, (tile, count) in enumerate(zip(tiles, nnz, strict=True))]}
    write_text(directory / "manifest.json", json.dumps(manifest, indent=1))
    return ShardedMatrix(directory)


@dataclass
class ShardedMatrix:
    """A visibility matrix stored as shards in ``directory`` (see the module docstring)."""

    directory: Path

    def __post_init__(self) -> None:
        """Read the manifest: ``OSError`` when it cannot be read, ``ValueError`` when it is
        not a manifest of this format and version."""
        self.directory = Path(self.directory)
        self.manifest = json.loads((self.directory / "manifest.json").read_text())
        if not isinstance(self.manifest, dict) or self.manifest.get("format") != FORMAT \
                or self.manifest.get("version") != VERSION:
            raise ValueError(f"{self.directory}: not a {FORMAT} v{VERSION} directory")
        try:
            self.shape = tuple(self.manifest["shape"])
            self.stats = BuildStats(**self.manifest["stats"])
            self.files = tuple(str(entry["file"]) for entry in self.manifest["shards"])
        except (KeyError, TypeError) as error:
            raise ValueError(f"{self.directory}: manifest.json is incomplete ({error!r})") \
                from error
        self._axes: VisibilityMatrix | None = None

    @property
    def nnz(self) -> int:
        return sum(s["nnz"] for s in self.manifest["shards"])

    def read_shard(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(rows, cols, data or None) of shard ``index`` (the file format above)."""
        with np.load(self.directory / self.manifest["shards"][index]["file"]) as f:
            return f["rows"], f["cols"], (f["data"] if "data" in f.files else None)

    def blocks(self) -> Iterator[TileResult]:
        """Each shard's block, one at a time, in candidate order."""
        for index, entry in enumerate(self.manifest["shards"]):
            rows, cols, data = self.read_shard(index)
            tile = Tile(entry["cam_lo"], entry["cam_hi"], entry["pos_lo"], entry["pos_hi"])
            yield TileResult(tile, rows, cols, data, int(entry["nnz"]), 0, 0, 0.0)

    def axes(self) -> VisibilityMatrix:
        """The candidates and target samples with an empty matrix: O(N + M) memory (read
        once, then kept)."""
        if self._axes is None:
            self._axes = VisibilityMatrix.load(self.directory / "axes.npz")
        return self._axes

    @property
    def candidates(self) -> CandidateTable:
        return self.axes().candidates

    @property
    def targets(self) -> TargetSamples:
        return self.axes().targets

    def times_seen(self, chosen: np.ndarray | None = None) -> np.ndarray:
        """(M,) how many of the ``chosen`` candidates (indices; default: all) see each
        target sample, streaming the shards (as :meth:`VisibilityMatrix.times_seen`)."""
        times = np.zeros(self.shape[1], dtype=np.int64)
        if chosen is None:
            times[:] = 1
        else:
            np.add.at(times, np.asarray(chosen, dtype=np.int64), 1)
        seen = np.zeros(self.shape[0], dtype=np.int64)
        for index, entry in enumerate(self.manifest["shards"]):
            if not times[entry["cam_lo"]:entry["cam_hi"]].any():
                continue
            rows, cols, _ = self.read_shard(index)
            seen += np.bincount(rows, weights=times[cols], minlength=self.shape[0]).astype(
                np.int64)
        return seen

    def summary(self) -> dict:
        """The numbers of :meth:`VisibilityMatrix.summary`, streaming the shards."""
        return matrix_summary(self, self.nnz, int((self.times_seen() == 0).sum()))

    def to_visibility(self) -> VisibilityMatrix:
        """The in-memory :class:`VisibilityMatrix` (the same CSR an in-memory build returns)."""
        axes = self.axes()
        matrix = assemble(self.blocks(), self.shape)
        return VisibilityMatrix(matrix, axes.candidates, axes.targets, self.stats)

