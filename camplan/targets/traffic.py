"""Random-walk traffic prior (dissertation §3.5.1, "Realistic Occupant Traffic Distribution").

States are (grid position, orientation) pairs of a regular target grid, plus one virtual exit
state. From a state, a walker

* with probability ``move`` steps to the grid neighbour its orientation points at — unless
  that neighbour is not free (an obstacle, a wall) or not on the grid, in which case it stays;
  a walker standing on an exit point (the grid point nearest an opening) leaves through the
  opening instead;
* otherwise turns: with probability ``toward`` to the orientation that leads, by the shortest
  path on the grid, to its destination opening, the rest shared equally by the others.

From the exit state walkers re-enter at the exit points, every orientation equally likely;
the destination is another opening (``destination="other"``, the default) or, as the
dissertation words it, the nearest one (``"nearest"``; see :func:`random_walk_prior`).
The stationary distribution of this chain (its left eigenvector for eigenvalue 1) weights the
target samples: people are found where the chain spends its time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.sparse.linalg import spsolve

from camplan.environment import Environment
from camplan.errors import StudyError
from camplan.targets.sampling import TargetSamples


@dataclass(frozen=True)
class TrafficPrior:
    """Stationary distribution of the random walk over a target grid.

    Attributes:
        probability: (P, O) probability of each (grid position, orientation) state, summing to 1
            (the exit state is left out and the rest renormalized).
        positions: (P, 2) grid positions in metres; ``thetas``: (O,) orientations in radians.
        spacing: grid step in metres.
        exit_points: indices (into ``positions``) of the grid points nearest each opening.
        residual: ‖π P − π‖₁ of the solved distribution (the convergence check).
        iterations: power iterations used (0 for the direct solve).
    """

    probability: np.ndarray
    positions: np.ndarray
    thetas: np.ndarray
    spacing: float
    exit_points: np.ndarray
    residual: float
    iterations: int

    def sample_weights(self, targets: TargetSamples) -> np.ndarray:
        """(M,) weights ρ_j of the target samples, summing to M (mean 1): each state's
        probability shared by its occluder-start samples."""
        orientation = _orientation_index(targets.theta, self.thetas)
        per_state = np.bincount(targets.position_index * len(self.thetas) + orientation,
                                minlength=self.probability.size)
        state = targets.position_index * len(self.thetas) + orientation
        weight = self.probability.ravel()[state] / per_state[state]
        return weight * len(targets) / weight.sum()

    def sample(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` continuous (xy (n, 2), theta (n,)) from the prior: a state by its
        probability, then a uniform point in its grid cell and a uniform angle in its
        orientation sector."""
        flat = self.probability.ravel()
        state = rng.choice(flat.size, size=n, p=flat / flat.sum())
        position, orientation = np.divmod(state, len(self.thetas))
        xy = self.positions[position] + rng.uniform(-0.5, 0.5, size=(n, 2)) * self.spacing
        sector = 2 * np.pi / len(self.thetas)
        theta = self.thetas[orientation] + rng.uniform(-0.5, 0.5, size=n) * sector
        return xy, np.mod(theta, 2 * np.pi)


def _orientation_index(theta: np.ndarray, thetas: np.ndarray) -> np.ndarray:
    difference = np.angle(np.exp(1j * (theta[:, None] - thetas[None, :])))
    return np.argmin(np.abs(difference), axis=1)


def _forward_neighbours(positions: np.ndarray, spacing: float,
                        steps: np.ndarray) -> np.ndarray:
    """(P, O) index of the grid point one ``steps[o]`` (integer cell offsets) away, or -1."""
    cells = np.round((positions - positions.min(axis=0)) / spacing).astype(np.int64)
    grid = np.full(tuple(cells.max(axis=0) + 3), -1, dtype=np.int64)  # +1 border each side
    grid[cells[:, 0] + 1, cells[:, 1] + 1] = np.arange(len(cells))
    moved = cells[:, None, :] + 1 + steps[None, :, :]
    return grid[moved[..., 0], moved[..., 1]]


def random_walk_prior(
    environment: Environment,
    targets: TargetSamples,
    spacing: float,
    move: float = 0.5,
    toward: float = 0.99,
    destination: str = "other",
    method: str = "direct",
    tolerance: float = 1e-10,
    max_iterations: int = 100_000,
) -> TrafficPrior:
    """Stationary distribution of the random walk on the target grid of ``targets``.

    Args:
        spacing: the grid step of the targets' positions (metres).
        move: probability of stepping forward; ``toward``: probability, when turning, of
            facing the shortest way to the walker's destination opening.
        destination: ``"other"`` — a walker entering at one opening heads for (and leaves at)
            another, chosen uniformly; ``"nearest"`` — the dissertation's literal wording, every
            walker heads for the nearest opening. With "nearest" a walker re-entering at an
            opening turns round and leaves at once, so nearly all the mass sits on the exit
            points (measured on hallway.yaml); "other" gives the through-traffic of Fig. 3.10.
        method: ``"direct"`` (sparse solve of π(I − P) = 0 with Σπ = 1) or ``"power"`` (power
            iteration of the lazy chain until the L1 change is below ``tolerance``).
    Raises ``StudyError`` when the environment has no opening.
    """
    if not environment.openings:
        raise StudyError("the random-walk prior needs at least one opening",
                         field="environment.openings")
    if not (0 < move < 1 and 0 <= toward <= 1):
        raise ValueError("need 0 < move < 1 and 0 <= toward <= 1")
    positions = targets.positions[:, :2]
    thetas = np.unique(targets.theta)
    n_pos, n_theta = len(positions), len(thetas)
    steps = np.column_stack([np.cos(thetas), np.sin(thetas)])
    steps = np.round(steps / np.abs(steps).max(axis=1, keepdims=True)).astype(np.int64)

    # Forward neighbour of every (position, orientation); -1 where the step leaves the grid or
    # crosses an obstacle (tested at the step's midpoint).
    neighbour = _forward_neighbours(positions, spacing, steps)
    source = np.repeat(np.arange(n_pos), n_theta)
    target = neighbour.ravel()
    linked = target >= 0
    midpoints = (positions[source[linked]] + positions[target[linked]]) / 2
    height = float(targets.position[0, 2])
    clear = environment.floor_free(midpoints, height)
    target[np.flatnonzero(linked)[~clear]] = -1
    neighbour = target.reshape(n_pos, n_theta)

    # Exit points, and the shortest-path distance of every grid point to each of them.
    exits = np.array([int(np.argmin(np.linalg.norm(
        positions - np.asarray(opening.centroid.coords)[0], axis=1)))
        for opening in environment.openings])
    has_edge = neighbour >= 0
    rows = np.repeat(np.arange(n_pos), n_theta)[has_edge.ravel()]
    cols = neighbour.ravel()[has_edge.ravel()]
    lengths = np.linalg.norm(positions[rows] - positions[cols], axis=1)
    graph = sp.csr_matrix((lengths, (rows, cols)), shape=(n_pos, n_pos))
    to_exit = dijkstra(graph.T, indices=exits)  # (E, P): distance from each point to exit e
    step_length = np.linalg.norm(positions[np.maximum(neighbour, 0)] - positions[:, None, :],
                                 axis=2)

    # One block of P·O states per destination: "nearest" has one block heading for (and
    # leaving at) whichever opening is nearest; "other" has one block per destination opening,
    # entered from every other opening (a single opening is its own destination).
    if destination == "nearest":
        blocks = [(to_exit.min(axis=0), np.unique(exits), np.unique(exits))]
    elif destination == "other":
        blocks = []
        for e, exit_point in enumerate(exits):
            entrances = np.delete(exits, e) if len(exits) > 1 else exits
            blocks.append((to_exit[e], np.array([exit_point]), entrances))
    else:
        raise ValueError(f"destination must be 'other' or 'nearest', not {destination!r}")
    block_size = n_pos * n_theta
    n_states = block_size * len(blocks) + 1
    exit_state = n_states - 1
    local = np.arange(block_size)
    p_of, o_of = np.divmod(local, n_theta)
    entries, reentry = [], []
    others = (1 - toward) / (n_theta - 1) if n_theta > 1 else 0.0
    for b, (distance, leave_at, entrances) in enumerate(blocks):
        offset = b * block_size
        via = np.where(has_edge, distance[np.maximum(neighbour, 0)] + step_length, np.inf)
        best = np.argmin(via, axis=1)  # the orientation that heads for this block's opening
        forward = np.where(neighbour.ravel() >= 0, neighbour.ravel() * n_theta + o_of, local)
        forward = np.where(np.isin(p_of, leave_at), exit_state, forward + offset)
        entries.append((local + offset, forward, np.full(block_size, move)))
        for o in range(n_theta):
            turn = np.where(best[p_of] == o, toward if n_theta > 1 else 1.0, others)
            entries.append((local + offset, offset + p_of * n_theta + o, (1 - move) * turn))
        reentry.append(offset + (entrances[:, None] * n_theta
                                 + np.arange(n_theta)[None, :]).ravel())
    reentry = np.concatenate(reentry)
    entries.append((np.full(reentry.size, exit_state), reentry,
                    np.full(reentry.size, 1.0 / reentry.size)))
    row, col, value = (np.concatenate(part) for part in zip(*entries, strict=True))
    transition = sp.csr_matrix((value, (row, col)), shape=(n_states, n_states))

    if method == "direct":
        system = (sp.identity(n_states, format="csr") - transition).T.tolil()
        system[0, :] = 1.0  # replace one balance equation by Σπ = 1
        rhs = np.zeros(n_states)
        rhs[0] = 1.0
        pi, iterations = spsolve(system.tocsc(), rhs), 0
    elif method == "power":
        pi = np.full(n_states, 1.0 / n_states)
        lazy = 0.5 * (sp.identity(n_states, format="csr") + transition)  # aperiodic, same π
        iterations, change = 0, np.inf
        while change >= tolerance:
            if iterations == max_iterations:
                raise RuntimeError(f"power iteration did not converge in {max_iterations} "
                                   "steps")
            updated = lazy.T @ pi
            change = np.abs(updated - pi).sum()
            pi, iterations = updated, iterations + 1
    else:
        raise ValueError(f"method must be 'direct' or 'power', not {method!r}")
    pi = np.maximum(pi, 0)
    pi /= pi.sum()
    residual = float(np.abs(transition.T @ pi - pi).sum())
    probability = pi[:-1].reshape(len(blocks), n_pos, n_theta).sum(axis=0)
    return TrafficPrior(probability / probability.sum(), positions, thetas, spacing, exits,
                        residual, iterations)
