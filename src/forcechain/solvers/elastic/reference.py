"""The reference of elastic contacts: Q2 handed whole to clarabel, an interior-point conic solver (optional
extra ``forcechain[elastic]``), then certified.

Chosen by measurement (docs/benchmarks.md, "Elastic contacts: the reference"): HiGHS's QP solver, an active-set
method, ran over ten minutes without an answer on 1 320 contacts at κ = 10⁶, where clarabel took 0.1 s.
In scaled units (forces by f_s, lengths by h_s, ρ_k = f_s/(k h_s)) clarabel solves

    minimise ½ ρ_k f·f + h0·f   subject to  Gᵀ f = F (zero cone),  −f + t = 0, t ≥ 0 (nonnegative cone)

and U is minus the multiplier of the equality (its stationarity reads ``ρ_k f + h0 − G U − t' = 0``, t' ≥ 0
the gap left after deflection). Unless its answer is within a thousandth of the certificate's tolerance, the
Newton polish (:mod:`.newton`) is run from its U and its set, and the better of the two is kept (the message
says which).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ...certificate import CERTIFICATE_TOL
from ...errors import InputError
from ..ipm.driver import normal_equations_for
from ..ipm.state import ScaledProblem
from ..settings import ElasticSettings, with_options
from .ipm import solution_of
from .newton import newton_polish

__all__ = ["solve_elastic_reference", "clarabel_available"]


def clarabel_available() -> bool:
    try:
        import clarabel  # noqa: F401
    except ImportError:
        return False
    return True


def solve_elastic_reference(problem, *, tol: float = CERTIFICATE_TOL, settings: ElasticSettings | None = None,
                            progress=None, **options):
    """Solve an elastic ``problem``'s Q2 by clarabel; a certified Solution (method "clarabel")."""
    try:
        import clarabel
    except ImportError:
        raise InputError("method 'clarabel' needs the clarabel package: pip install 'forcechain[elastic]' "
                         "(or clarabel), or use method='ipm'") from None
    t0 = time.perf_counter()
    st = with_options(settings or ElasticSettings(), options, "clarabel")
    sc = ScaledProblem.of(problem)
    fs, hs = sc.force_scale, sc.gap_scale
    k = problem.contact_stiffness * hs / fs
    N, m = problem.n_contacts, problem.n_dof
    P = sp.diags(np.full(N, 1.0 / k)).tocsc()
    A = sp.vstack([problem.G.T.tocsr(), -sp.identity(N, format="csr")]).tocsc()
    b = np.concatenate([sc.F, np.zeros(N)])
    cones = [clarabel.ZeroConeT(m), clarabel.NonnegativeConeT(N)]
    cs = clarabel.DefaultSettings()
    cs.verbose = False
    cs.tol_gap_abs = cs.tol_gap_rel = cs.tol_feas = st.reference_tol
    cs.tol_ktratio = 1e-8
    out = clarabel.DefaultSolver(P, sc.h0.copy(), A, b, cones, cs).solve()
    f = np.asarray(out.x, dtype=np.float64)
    z = np.asarray(out.z, dtype=np.float64)
    U, gap = -z[:m], z[m:]  # gap: the multiplier of f ≥ 0, the gap left after deflection
    version = f"clarabel {clarabel.__version__}"
    what = f"clarabel {out.status} in {out.iterations} iterations"
    done = dict(method="clarabel", version=version, t0=t0, tol=tol, iterations=int(out.iterations))
    sol = solution_of(problem, np.maximum(f, 0.0) * fs, U * hs, message=what, **done)
    if sol.success and sol.certificate.worst <= 1e-3 * tol:
        return sol  # else polished: clarabel's answers sit just inside the tolerance (its own are ~1e-11 on gaps)
    ne = normal_equations_for(problem, st.ipm)
    try:
        res = newton_polish(ne, sc, k, U, st, tol, active=f > gap)
    finally:
        ne.free()
    pol = solution_of(problem, res.f * fs, res.U * hs, message=f"{what} (worst relative residual "
                      f"{sol.certificate.worst:.1e}), then Newton polish in {res.iterations} step(s)", **done)
    return pol if pol.certificate.worst < sol.certificate.worst else sol
