"""The linear algebra of Jacobian methods, written once: pseudo-inverse, DLS, Newton correction.

- `pseudo_inverse`: Moore-Penrose `J^+` by SVD with a rank cutoff (Golub and Van Loan,
  "Matrix Computations", Sec. 5.5).
- `damped_least_squares`: the DLS step `J^T (J J^T + lambda^2 I)^-1 e`, damped only
  near a singularity (Nakamura and Hanafusa 1986; Chiaverini 1997).
- `newton_correction`: Newton steps back onto `F(x) = 0` with DLS steps, a step cap, and
  bounds kept by an active set; the one correction used by IK families, null-space
  ascent and the constraint-manifold projection.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def pseudo_inverse(
    J: np.ndarray, *, rcond: float = 1e-10, scale: float | None = None
) -> np.ndarray:
    """Moore-Penrose pseudo-inverse (n, m) of J (m, n).

    Singular values below `rcond * scale` are dropped; `scale` defaults to J's largest
    singular value (pass the unprojected Jacobian's to treat a projected one correctly).
    """
    J = np.atleast_2d(np.asarray(J, dtype=float))
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    cut = rcond * (S[0] if scale is None else scale) if S.size else 0.0
    inv = np.divide(1.0, S, out=np.zeros_like(S), where=S > cut)
    return (Vt.T * inv) @ U.T


def damped_least_squares(J: np.ndarray, e: np.ndarray, eps2: float, lam2: float) -> np.ndarray:
    """The DLS step `J^T (J J^T + lambda^2 I)^-1 e` (n,), for any number of rows.

    `lambda^2 = (1 - sigma_min^2 / eps^2) lambda_max^2` below `sigma_min < eps` (Chiaverini
    1997), 0 elsewhere: undamped (Gauss-Newton) away from singularities. `sigma_min^2` is
    the smallest eigenvalue of `J J^T`, in closed form for one or two rows.
    (`planner.kinematics.ik.DampedLeastSquares` is the same law as an IK method, with a
    Cholesky fast path and the damping faded out as the error vanishes.)
    """
    A = J.dot(J.T)
    k = A.shape[0]
    if k == 1:
        w0 = A[0, 0]
    elif k == 2:
        half = 0.5 * (A[0, 0] + A[1, 1])
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        w0 = half - math.sqrt(max(half * half - det, 0.0))
    else:
        w0 = np.linalg.eigvalsh(A)[0]
    if w0 < eps2:
        A = A + ((1.0 - max(w0, 0.0) / eps2) * lam2 + 1e-12) * np.eye(k)
    return J.T.dot(np.linalg.solve(A, e))


def newton_correction(
    x: np.ndarray,
    residual: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    *,
    tolerance: float,
    max_iterations: int,
    eps2: float = 0.05**2,
    lam2: float = 0.05**2,
    max_step: float = np.inf,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    clamp: Callable[[np.ndarray], None] | None = None,
    stall: int | None = 4,
) -> bool:
    """Move x (in place) onto `residual(x) = 0` by damped Newton steps; True if |F| <= tolerance.

    Each step is `dx = -DLS(J, F)`, scaled so no coordinate moves more than `max_step`.
    With bounds, coordinates a step would push out stop at their bound and the others
    take the rest of the correction (an active set); `clamp(x)` (in place) then applies
    any further bound (e.g. slack balls). After `stall` steps without halving |F|^2 the
    correction gives up (None: never).
    """
    tol2 = tolerance * tolerance
    best = np.inf
    stalled = 0
    bounded = lower is not None and upper is not None
    for _ in range(max_iterations):
        F = residual(x)
        f2 = F.dot(F)
        if f2 <= tol2:
            return True
        if f2 < 0.5 * best:
            best, stalled = f2, 0
        else:
            stalled += 1
            if stall is not None and stalled > stall:
                return False
        J = jacobian(x)
        dx = damped_least_squares(J, -F, eps2, lam2)
        peak = np.abs(dx).max()
        if peak > max_step:
            dx *= max_step / peak
        xn = x + dx
        if bounded:
            out = (xn < lower) | (xn > upper)
            if out.any():
                np.clip(xn, lower, upper, out=xn)
                fixed = (xn - x) * out
                dx = damped_least_squares(J * ~out, -F - J.dot(fixed), eps2, lam2)
                peak = np.abs(dx).max()
                if peak > max_step:
                    dx *= max_step / peak
                xn = x + fixed + dx * ~out
        if clamp is not None:
            clamp(xn)
        x[:] = xn
    F = residual(x)
    return bool(F.dot(F) <= tol2)


__all__ = ["damped_least_squares", "newton_correction", "pseudo_inverse"]
