"""``sdp``: the Lovász–Schrijver N+ lift-and-project relaxation of the BIP (§4.2.4, Table 4.2).

Modules by job: `sizing` (options, size estimate, which products are lifted), `lifting` (the
model), `dual` (the cvxpy solve and its safe dual bound; `sdp_bound`), `solver` (the ``sdp``
solver and the rounding of the moment matrix).

The BIP of `camplan.problems.formulation` (columns z = (b, x, pair variables), rows
``row_lower ≤ K z ≤ row_upper``) is lifted once (dissertation eq. 4.6 and steps 1–5):

- a symmetric matrix variable Y over (1, z_L) — the *lifted* columns L — with Y ⪰ 0,
  y_00 = 1 and y_ii = y_0i (the binary condition z_i² = z_i); y_0i stands for z_i;
- every linear constraint a·z ≤ c (each finite side of a row; equalities a·z = c) is kept and
  multiplied by z_l and by (1 − z_l) for its *multipliers* l ∈ L, and every product z_i z_l
  is replaced by the matrix entry y_il (or by a product variable w_il when z_i is not lifted);
- the bounds 0 ≤ z ≤ 1 multiplied the same way give, for every product that occurs,
  0 ≤ y_il ≤ y_0i, y_il ≤ y_0l, y_0i + y_0l − y_il ≤ 1 (the McCormick inequalities).

Every column of the supported BIPs may be taken binary without changing the optimum (x_j and
the stereo / localization pair variables equal 0/1 functions of b at some optimal solution),
so the lifted set is a valid relaxation, and it contains the LP relaxation's constraints:
``LP bound ≥ SDP bound ≥ optimum`` for FIX (reversed for MIN). Fixed columns (forced-in/out
candidates) are substituted before lifting. The connectivity family (flows with large bounds)
is not supported.

Size control (each choice only removes constraints or moves variables out of the PSD block, so
the bound can only get weaker — never invalid — and stays at least as tight as the LP bound,
whose constraints are always kept):

``products="related"`` (default)
    Lift only the products that occur: each constraint times the variables that appear in it
    and, for constraints without target indicators (camera limit, budget, location and
    exactly-one groups), the indicators x_j of the targets their cameras see (that share a
    coverage row with them) — "at most one camera of this group serves target j",
    "Σ_i y_ij ≤ m x_j". On the Table 4.2 instances it comes close to the full operator's
    bound with a fraction of its non-zeros (measured: ``results/table_4_2.md``).
``products="own"``
    Each constraint times its own variables only: the smallest model, weaker.
``products="all"``
    Every constraint times every variable: the full N+ operator.
``lift="auto"`` (default)
    ``"all"`` while the PSD order 1 + columns is at most `AUTO_FULL_ORDER` (150), else
    ``"cameras"``: SCS converges much more slowly with the order, while the bound moves little
    (``results/table_4_2.md``).
``lift="all"``
    Y is indexed by every column (cameras, coverage indicators x, pair variables).
``lift="cameras"``
    Y is indexed by the camera columns b only; the other columns and their products with the
    multipliers (x_j b_l, ...) become ordinary variables in [0, 1] with their McCormick
    inequalities. The PSD order drops from 1 + N + M' to 1 + N (the M' target rows usually
    outnumber the N candidates).

The lifted size (PSD order, rows, non-zeros, estimated peak memory) is computed before
anything proportional to it is allocated and reported in ``result.info`` (``lifted_*``);
when the estimate exceeds ``memory_limit`` (bytes; default 8 GB, sane for a 24 GB machine)
the solver raises `SdpTooLargeError` naming the options that would shrink the model, instead
of exhausting memory. `lifted_size` reports the size without building anything. With a
``time_limit`` too short to even set the model up (estimated from its size), the greedy
placement is returned without a bound.

Backends, through cvxpy: SCS (default; first order, memory linear in the model) or Clarabel
(``backend="clarabel"``; interior point, accurate; its dense PSD block grows with the fourth
power of the order, so the memory check refuses it beyond an order of about 160, and it is
slow well before).

Valid bound at any accuracy: the reported bound is not the backend's primal objective (an
approximate SCS solution may lie on either side of the true SDP value) but a *safe dual bound*:
with the backend's multipliers λ ≥ 0 (inequalities; negative entries clipped) and μ
(equalities), weak duality gives, for every feasible (Y, u),

    c·v ≥ −λ·h − μ·e + T · min(0, λ_min(S)) + Σ_k min(0, s_k)   (minimization form)

where S = C + G_Yᵀλ + E_Yᵀμ (symmetrized) is the dual slack matrix, T ≥ tr(Y) = 1 + Σ y_0i
(1 + the LP relaxation's maximum of Σ z_L, one small HiGHS LP), and s the reduced costs of
the variables u ∈ [0, 1] outside Y. The PSD correction is the price of the multipliers' dual
infeasibility: zero for an exact dual solution, small for a converged one; the bound stays
valid for *any* multipliers — after a time limit, an iteration cap or an inaccurate solve too.
A relative margin of 1e-9 covers floating-point rounding in the evaluation. ``result.bound``
is this safe bound (rounded to the objective's integer lattice when it has one); ``info``
keeps ``safe_bound`` (not rounded), ``sdp_value`` (the backend's primal objective) and
``psd_correction``.

Placement: y_0i of the cameras are rounded and repaired as in ``lp``
(`camplan.solvers._repair.best_rounding`: rounding by decreasing value, greedy repair and
improvement), and ``rounds`` seeded randomized roundings draw b ~ N(y_0, Y_bb − y_0 y_0ᵀ) (the
moment matrix's mean and covariance), each repaired the same way; the best feasible placement
is kept (``info["rounding"]`` says which). The status is "optimal" when the placement meets
the bound, "time_limit" after a time limit, "feasible" otherwise.
"""

from camplan.solvers.sdp.dual import SdpSolution, safe_bound, sdp_bound, solve_lifted
from camplan.solvers.sdp.lifting import LiftedModel, lifted_model
from camplan.solvers.sdp.sizing import (
    AUTO_FULL_ORDER,
    BACKENDS,
    DEFAULT_MEMORY_LIMIT,
    LIFTS,
    PRODUCTS,
    LiftedSize,
    SdpTooLargeError,
    lifted_size,
)
from camplan.solvers.sdp.solver import Sdp

__all__ = [
    "AUTO_FULL_ORDER",
    "BACKENDS",
    "DEFAULT_MEMORY_LIMIT",
    "LIFTS",
    "PRODUCTS",
    "LiftedModel",
    "LiftedSize",
    "Sdp",
    "SdpSolution",
    "SdpTooLargeError",
    "lifted_model",
    "lifted_size",
    "safe_bound",
    "sdp_bound",
    "solve_lifted",
]
