"""The visibility matrix v_ij = I_b(Λ_j | Υ_i): sparse, targets × candidates (§3.3)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from camplan.atomic import atomic_path
from camplan.cameras import CameraType, CandidateTable
from camplan.targets import TargetSamples
from camplan.visibility.matrix_file import read_matrix_arrays


@dataclass
class BuildStats:
    """What building one matrix took. Pairs count candidate × target-sample combinations;
    ``chunks`` is the number of tiles, ``workers`` the threads or Dask workers that ran them,
    ``bytes_returned`` the bytes of sparse blocks the tiles handed back. ``occlusion_seconds``
    sums the segment queries' time over all workers (so with several workers it can exceed
    the wall-clock ``seconds``). ``undecided`` counts the pairs the fused kernel left to the
    reference conditions (values within round-off of a threshold). ``occlusion_cpu_seconds``
    is the CPU time of the segment queries (steadier than wall time on a loaded machine).
    ``kernel_cpu_seconds`` is the CPU time of the fused cheap-test kernel, ``tile_cpu_seconds``
    that of the tiles' whole work (kernel, occlusion and the rest), and ``caller_cpu_seconds``
    the calling thread's CPU time outside the tiles (preparation, planning, assembly): the
    part no worker can share. ``assembly_seconds`` is the wall time of the final CSR fill
    after the last tile (0 with shards; each block's rows are counted as it arrives).
    ``bytes_sent`` counts the pickled context the client sent to a Dask cluster (0 on
    threads): its scene once per worker, each span of the targets once."""

    backend: str
    pairs: int = 0
    position_pairs: int = 0
    survived_cheap_tests: int = 0
    segments_cast: int = 0
    visible: int = 0
    chunks: int = 0
    seconds: float = 0.0
    occlusion_seconds: float = 0.0
    workers: int = 1
    bytes_returned: int = 0
    undecided: int = 0
    occlusion_cpu_seconds: float = 0.0
    kernel_cpu_seconds: float = 0.0
    tile_cpu_seconds: float = 0.0
    caller_cpu_seconds: float = 0.0
    assembly_seconds: float = 0.0
    bytes_sent: int = 0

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
        return matrix_summary(self, int(self.matrix.nnz), self.unseen(1).size)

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


def matrix_summary(vm, nnz: int, unseen: int) -> dict:
    """The numbers of :meth:`VisibilityMatrix.summary` for any matrix with ``shape``,
    ``targets``, ``candidates`` and ``stats`` (an in-memory or a sharded one), given its
    ``nnz`` and the number of target samples no candidate sees."""
    m, n = vm.shape
    info = {"targets": m, "candidates": n, "nonzeros": nnz, "density": nnz / max(m * n, 1),
            "target_positions": vm.targets.n_positions,
            "locations": int(np.unique(vm.candidates.location).size),
            "unseen_targets": int(unseen)}
    if vm.stats is not None:
        info.update({key: value for key, value in asdict(vm.stats).items()})
        info["pruned_before_casting"] = vm.stats.pruned_before_casting
    return info
