"""The visibility matrix v_ij = I_b(Λ_j | Υ_i): sparse, targets × candidates (§3.3)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from camplan import interrupt
from camplan.atomic import atomic_path
from camplan.cameras import CameraType, CandidateTable
from camplan.cameras.model import pixel_density
from camplan.environment import Environment
from camplan.progress import progress_bar
from camplan.targets import TargetSamples
from camplan.visibility.backends import DEFAULT_TOLERANCE, make_backend
from camplan.visibility.conditions import CameraArrays, orientation_stage, position_stage_block
from camplan.visibility.matrix_file import read_matrix_arrays

#: Target-level pairs evaluated at once; bounds the builder's memory (about 0.5 kB a pair).
DEFAULT_PAIRS_PER_CHUNK = 1 << 20


@dataclass
class BuildStats:
    """What building one matrix took. Pairs count candidate × target-sample combinations;
    ``occlusion_seconds`` is the part of ``seconds`` spent in the segment queries."""

    backend: str
    pairs: int = 0
    position_pairs: int = 0
    survived_cheap_tests: int = 0
    segments_cast: int = 0
    visible: int = 0
    chunks: int = 0
    seconds: float = 0.0
    occlusion_seconds: float = 0.0

    @property
    def pruned_before_casting(self) -> int:
        return self.pairs - self.survived_cheap_tests


@dataclass
class VisibilityMatrix:
    """Sparse visibility of every target sample from every candidate.

    Attributes:
        matrix: CSR, shape (M targets, N candidates), float32; nonzero ⇔ visible. Values are 1
            (``values="binary"``) or the pixel density ρ = ‖l'‖/(2w) in px/m (``"density"``).
        candidates: the N candidates (columns).
        targets: the M target samples (rows).
        stats: how the matrix was built (None after :meth:`load`).
    """

    matrix: sp.csr_matrix
    candidates: CandidateTable
    targets: TargetSamples
    stats: BuildStats | None = field(default=None)

    @property
    def shape(self) -> tuple[int, int]:
        return self.matrix.shape

    @property
    def density(self) -> float:
        """Fraction of nonzero entries."""
        m, n = self.matrix.shape
        return self.matrix.nnz / max(m * n, 1)

    def binary(self) -> sp.csr_matrix:
        """The 0/1 matrix (int8 CSR) with the same pattern."""
        ones = sp.csr_matrix((np.ones(self.matrix.nnz, dtype=np.int8), self.matrix.indices,
                              self.matrix.indptr), shape=self.matrix.shape)
        return ones

    def times_seen(self, chosen: np.ndarray | None = None) -> np.ndarray:
        """(M,) how many of the ``chosen`` candidates (default: all) see each target sample."""
        binary = self.binary()
        if chosen is None:
            return np.asarray(binary.sum(axis=1)).ravel().astype(np.int64)
        indicator = np.zeros(self.matrix.shape[1], dtype=np.int64)
        np.add.at(indicator, np.asarray(chosen, dtype=np.int64), 1)
        return binary @ indicator

    def unseen(self, k: int = 1) -> np.ndarray:
        """Indices of target samples that fewer than ``k`` candidates can see."""
        return np.flatnonzero(self.times_seen() < k)

    def summary(self) -> dict:
        """Plain numbers for the CLI and reports."""
        m, n = self.matrix.shape
        info = {"targets": m, "candidates": n, "nonzeros": int(self.matrix.nnz),
                "density": self.density, "target_positions": self.targets.n_positions,
                "locations": int(np.unique(self.candidates.location).size),
                "unseen_targets": int(self.unseen(1).size)}
        if self.stats is not None:
            info.update({key: value for key, value in asdict(self.stats).items()})
            info["pruned_before_casting"] = self.stats.pruned_before_casting
        return info

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> Path:
        """Write one ``.npz`` atomically (a temporary file renamed into place)."""
        path = Path(path)
        csr, cand, tgt = self.matrix.tocsr(), self.candidates, self.targets
        types = cand.camera_types
        arrays = {
            "data": csr.data, "indices": csr.indices, "indptr": csr.indptr,
            "shape": np.asarray(csr.shape, dtype=np.int64),
            "candidate_position": cand.position, "candidate_yaw": cand.yaw,
            "candidate_pitch": cand.pitch, "candidate_type": cand.type,
            "candidate_location": cand.location, "candidate_mount": cand.mount,
            "camera_type_name": np.asarray([t.name for t in types]),
            "camera_type_intrinsics": np.asarray(
                [[t.width, t.height, t.fx, t.fy, t.d_min, t.d_max, t.cost] for t in types]),
            "target_position": tgt.position, "target_theta": tgt.theta,
            "target_beta_start": tgt.beta_start, "target_weight": tgt.weight,
            "target_position_index": tgt.position_index, "target_region": tgt.region,
            "target_model": np.asarray([tgt.half_width, tgt.angle_of_view, tgt.min_pixels,
                                        tgt.occluder_width, tgt.guaranteed_occluder]),
        }
        with atomic_path(path) as temporary, open(temporary, "wb") as stream:
            np.savez_compressed(stream, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> VisibilityMatrix:
        """Read a matrix written by :meth:`save`; every array is checked first and a bad
        file raises a one-line `camplan.errors.MatrixFileError` naming it."""
        f = read_matrix_arrays(path)
        matrix = sp.csr_matrix((f["data"], f["indices"], f["indptr"]),
                               shape=tuple(int(s) for s in f["shape"]))
        types = [CameraType(str(name), int(row[0]), int(row[1]), *map(float, row[2:]))
                 for name, row in zip(f["camera_type_name"], f["camera_type_intrinsics"],
                                      strict=True)]
        candidates = CandidateTable(f["candidate_position"], f["candidate_yaw"],
                                    f["candidate_pitch"], f["candidate_type"],
                                    f["candidate_location"], types, f["candidate_mount"])
        half_width, angle_of_view, min_pixels, occluder, guaranteed = f["target_model"]
        targets = TargetSamples(f["target_position"], f["target_theta"],
                                f["target_beta_start"], f["target_weight"],
                                f["target_position_index"], float(half_width),
                                float(angle_of_view), float(min_pixels), float(occluder),
                                float(guaranteed), f["target_region"])
        return cls(matrix, candidates, targets)


def _expand_to_samples(pair_position: np.ndarray, offsets: np.ndarray):
    """For (candidate, position) pairs, every target sample at that position.

    Returns ``(pair, sample)``: for each expanded row, the index of its position pair and the
    target-sample row."""
    counts = offsets[pair_position + 1] - offsets[pair_position]
    pair = np.repeat(np.arange(len(pair_position)), counts)
    first = np.repeat(offsets[pair_position] - (np.cumsum(counts) - counts), counts)
    return pair, first + np.arange(counts.sum())


def visibility_matrix(
    environment: Environment,
    candidates: CandidateTable,
    targets: TargetSamples,
    backend: str = "auto",
    chunk_size: int | None = None,
    values: str = "binary",
    tolerance: float = DEFAULT_TOLERANCE,
    progress: bool | None = None,
) -> VisibilityMatrix:
    """Build the visibility matrix of ``targets`` (rows) from ``candidates`` (columns).

    Work is chunked over candidates (``chunk_size`` candidates at a time; by default as many
    as keep about a million target-level pairs in flight), so memory stays bounded. Per chunk:
    depth of field and field of view per (candidate, target position); then, for survivors,
    angle of view, mutual occlusion and the pixel threshold per target sample; then one
    environment-occlusion segment per surviving (candidate, position) — orientations and
    occluder starts at a position share the line of sight, so it is cast once.

    Args:
        backend: ``"embree"``, ``"fcl"`` or ``"auto"`` (embree when importable).
        values: ``"binary"`` (1 where visible) or ``"density"`` (pixel density, px/m).
        tolerance: metres cut from both ends of each segment (see :mod:`.backends`).
        progress: show a progress bar (None: only in a terminal or notebook).
    """
    if values not in ("binary", "density"):
        raise ValueError(f"values must be 'binary' or 'density', not {values!r}")
    started = time.perf_counter()
    occlusion = make_backend(backend, environment.mesh, tolerance)
    n, m = len(candidates), len(targets)
    centres = targets.positions
    offsets = targets.position_offsets
    n_positions = len(centres)
    if chunk_size is None:
        chunk_size = max(1, DEFAULT_PAIRS_PER_CHUNK // max(m, 1))
    cameras = CameraArrays.of(candidates)
    stats = BuildStats(backend=occlusion.name, pairs=n * m, position_pairs=n * n_positions)
    rows, cols, data = [], [], []
    with progress_bar(n, "visibility", progress) as advance:
        for first in range(0, n, chunk_size):
            interrupt.check()  # Ctrl-C under stop_on_sigint: stop between chunks
            chunk = np.arange(first, min(first + chunk_size, n))
            in_view = position_stage_block(cameras, chunk, centres)
            cam, pos = np.nonzero(in_view)
            cam = chunk[cam]
            pair, tgt = _expand_to_samples(pos, offsets)
            ok, length = orientation_stage(cameras, targets, cam[pair], tgt)
            pair, tgt, length = pair[ok], tgt[ok], length[ok]
            stats.survived_cheap_tests += int(pair.size)
            cast, back = np.unique(pair, return_inverse=True)
            stats.segments_cast += int(cast.size)
            cast_started = time.perf_counter()
            blocked = occlusion.blocked(cameras.position[cam[cast]], centres[pos[cast]])
            stats.occlusion_seconds += time.perf_counter() - cast_started
            seen = ~blocked[back.ravel()]
            rows.append(tgt[seen].astype(np.int32))  # int32 halves what the chunks keep
            cols.append(cam[pair[seen]].astype(np.int32))
            data.append(pixel_density(length[seen], targets.half_width) if values == "density"
                        else np.ones(int(seen.sum())))
            stats.chunks += 1
            advance(len(chunk))
    row, col = np.concatenate(rows), np.concatenate(cols)
    value = np.concatenate(data).astype(np.float32)
    matrix = sp.csr_matrix((value, (row, col)), shape=(m, n))
    matrix.sort_indices()
    stats.visible = int(matrix.nnz)
    stats.seconds = time.perf_counter() - started
    return VisibilityMatrix(matrix, candidates, targets, stats)
