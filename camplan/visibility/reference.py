"""The vectorised numpy matrix builder that preceded the fused kernels, kept as their reference.

Tests assert that :func:`camplan.visibility_matrix` returns this builder's CSR bit for bit, and
``benchmarks/visibility.py`` times the two side by side. It evaluates the conditions of
:mod:`.conditions` on arrays the size of a chunk's pairs (about 0.5 kB a pair), so it is slow
and memory-hungry; use it for nothing else.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from camplan.cameras import CandidateTable
from camplan.cameras.model import pixel_density
from camplan.environment import Environment
from camplan.targets import TargetSamples
from camplan.visibility.backends import DEFAULT_TOLERANCE, make_backend
from camplan.visibility.conditions import CameraArrays, orientation_stage, position_stage_block

#: Target-level pairs evaluated at once.
PAIRS_PER_CHUNK = 1 << 20


def _expand_to_samples(pair_position: np.ndarray, offsets: np.ndarray):
    """For (candidate, position) pairs, every target sample at that position:
    ``(pair, sample)`` per expanded row."""
    counts = offsets[pair_position + 1] - offsets[pair_position]
    pair = np.repeat(np.arange(len(pair_position)), counts)
    first = np.repeat(offsets[pair_position] - (np.cumsum(counts) - counts), counts)
    return pair, first + np.arange(counts.sum())


def reference_matrix(environment: Environment, candidates: CandidateTable,
                     targets: TargetSamples, backend: str = "auto", values: str = "binary",
                     tolerance: float = DEFAULT_TOLERANCE) -> tuple[sp.csr_matrix, dict]:
    """(CSR (M, N) float32, counts) built chunk by chunk with numpy; counts holds
    ``survived``, ``segments`` and ``occlusion_seconds``."""
    import time

    occlusion = make_backend(backend, environment.mesh, tolerance)
    n, m = len(candidates), len(targets)
    centres, offsets = targets.positions, targets.position_offsets
    chunk_size = max(1, PAIRS_PER_CHUNK // max(m, 1))
    cameras = CameraArrays.of(candidates)
    counts = {"survived": 0, "segments": 0, "occlusion_seconds": 0.0}
    rows, cols, data = [np.zeros(0, np.int32)], [np.zeros(0, np.int32)], [np.zeros(0)]
    for first in range(0, n, chunk_size):
        chunk = np.arange(first, min(first + chunk_size, n))
        cam, pos = np.nonzero(position_stage_block(cameras, chunk, centres))
        cam = chunk[cam]
        pair, tgt = _expand_to_samples(pos, offsets)
        ok, length = orientation_stage(cameras, targets, cam[pair], tgt)
        pair, tgt, length = pair[ok], tgt[ok], length[ok]
        counts["survived"] += int(pair.size)
        cast, back = np.unique(pair, return_inverse=True)
        counts["segments"] += int(cast.size)
        started = time.perf_counter()
        blocked = occlusion.blocked(cameras.position[cam[cast]], centres[pos[cast]])
        counts["occlusion_seconds"] += time.perf_counter() - started
        seen = ~blocked[back.ravel()]
        rows.append(tgt[seen].astype(np.int32))
        cols.append(cam[pair[seen]].astype(np.int32))
        data.append(pixel_density(length[seen], targets.half_width) if values == "density"
                    else np.ones(int(seen.sum())))
    matrix = sp.csr_matrix((np.concatenate(data).astype(np.float32),
                            (np.concatenate(rows), np.concatenate(cols))), shape=(m, n))
    matrix.sort_indices()
    return matrix, counts
