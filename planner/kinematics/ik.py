"""Jacobian inverse kinematics: pseudo-inverse, weighted pseudo-inverse, DLS and SDLS.

One loop for every method (Siciliano et al. 2009, Sec. 3.7): from a seed, repeat
`q <- q + dq(J, e)` until the error is below the tolerance. The full-pose error is the
SE(3) log `e = log6(T_frame^-1 T_target)` (6,), [m] over [rad], with the frame's local
Jacobian; the position-only error is `R^T (p_target - p)` (3,) with the linear rows.
A method maps (J, e) to a step `dq`; the methods live in `METHODS`, selected by name:

- `pinv`: `J^+ = J^T (J J^T)^-1`, the least-norm step (Moore-Penrose, by eigen-decomposition
  of `J J^T` with a rank cutoff).
- `wpinv`: `J_W^+ = W^-1 J^T (J W^-1 J^T)^-1`, minimising `dq^T W dq`, with `W` the inverse
  joint ranges (the weighted least-norm solution, Siciliano et al. 2009, Sec. 3.5.1).
- `dls`: `J^T (J J^T + lambda^2 I)^-1` with `lambda^2 = (1 - (sigma_min / eps)^2) lambda_max^2`
  below `sigma_min < eps` (Nakamura and Hanafusa 1986; Chiaverini 1997), faded out as
  the error vanishes so that the last iterations are Gauss-Newton.
- `sdls`: selectively damped least squares (Buss and Kim 2005): each singular direction's
  step is clamped by how far its joints can move the end effector.

Joint limits are kept by an active set: joints a step would push past a limit stop there,
their columns are removed and the rest of the error is solved again by the same method;
a joint resting on a limit stays held while the error pulls it outward (`J^T e`).
An attempt ends when the error stops falling (`stall_iterations`) or after
`max_iterations`; the next one starts from the best of `restart_candidates` uniformly
random configurations, until the time budget is spent. See docs/kinematics.md.

With `compiled` (the default) the loop of `dls`, `pinv` and `wpinv` runs in one compiled
call (`planner.kinematics.ik_kernel`: the same algorithm with the chain's FK and Jacobian
inlined, about 1 us an iteration instead of about 20): the time budget then buys hundreds
of restarts. `sdls`, and `compiled=False`, run the Python loop below.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import ClassVar

import eigenpy  # Pinocchio's linear algebra bindings: a 6x6 eigen-solve in ~4 us, numpy's ~10 us
import numpy as np
import pinocchio as pin

from planner.errors import IkMethodNotFound, InvalidValue
from planner.kinematics import ik_kernel
from planner.kinematics.chain import Chain, chain_pose
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.linalg import newton_correction
from planner.model.robot import Robot

_LOCAL = pin.ReferenceFrame.LOCAL
_EIGEN_OPTIONS = eigenpy.DecompositionOptions.ComputeEigenvectors
_SUCCESS = eigenpy.ComputationInfo.Success


@dataclass(frozen=True)
class IkSettings:
    """Knobs of the IK loop and of its methods."""

    method: str = "dls"  # a key of METHODS
    tolerance: float = 1e-5  # on |e|: [m] and [rad] stacked (full pose) or [m] (position)
    time_budget: float = 5e-3  # [s] for the whole call, restarts included
    max_iterations: int = 60  # per attempt
    stall_iterations: int = 4  # restart after this many iterations without a 10 % drop of |e|
    max_step: float = 1.0  # [rad] or [m], largest joint change in one iteration
    position_only: bool = False  # reach the position only; orientation is free
    restarts: bool = True  # random restarts until the time budget is spent
    restart_candidates: int = 4  # a restart starts from the best (least |e|) of this many samples
    iteration_budget: int | None = None  # also stop after this many iterations (reproducible)
    seed: int = 0  # of the restart sampler
    compiled: bool = True  # dls, pinv, wpinv: the whole loop compiled (ik_kernel); sdls: Python
    rcond: float = 1e-6  # pinv, wpinv, sdls: singular values below rcond * sigma_max are dropped
    singular_threshold: float = 0.05  # dls: eps, damping starts when sigma_min < eps
    max_damping: float = 0.15  # dls: lambda_max
    damping_error: float = 1.0  # dls: damping fades as |e| falls below this [m, rad]
    sdls_max_step: float = np.pi / 4  # sdls: gamma_max [rad]

    def __post_init__(self):
        for name in (
            "tolerance",
            "time_budget",
            "max_step",
            "rcond",
            "singular_threshold",
            "max_damping",
            "damping_error",
            "sdls_max_step",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidValue(f"IK setting '{name}'", f"expected a positive number, got {v!r}")
        for name in ("max_iterations", "stall_iterations", "restart_candidates"):
            if int(getattr(self, name)) < 1:
                raise InvalidValue(f"IK setting '{name}'", "expected a positive integer")


@dataclass(frozen=True)
class IkResult:
    """The outcome of one IK call: the best configuration found and how it was found."""

    q: np.ndarray  # (dof,) the solution if `solved`, else the configuration of least error
    solved: bool
    error: float  # |e| at q
    iterations: int  # over all attempts
    restarts: int
    time: float  # [s]
    method: str
    position_error: float = 0.0  # [m]
    rotation_error: float = 0.0  # [rad] (0 for position-only targets)


def _eigh(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors of a small symmetric matrix."""
    es = eigenpy.SelfAdjointEigenSolver(A, _EIGEN_OPTIONS)
    return es.eigenvalues(), es.eigenvectors()


class _Inverse:
    """`A^-1` of a symmetric positive definite A if its smallest eigenvalue is surely above a bound.

    The fast path of the methods: a Cholesky factorisation and `lambda_min >= 1 / tr(A^-1)`
    certify, without an eigen-decomposition, that no damping or rank cutoff applies.
    """

    def __init__(self, m: int):
        self._llt = eigenpy.LLT(np.eye(m))
        self._eye = np.eye(m)

    def __call__(self, A: np.ndarray, min_eigenvalue: float) -> np.ndarray | None:
        self._llt.compute(A)
        if self._llt.info() != _SUCCESS:  # not positive definite: the exact path decides
            return None
        A_inv = self._llt.solve(self._eye)
        return A_inv if 0.0 < A_inv.trace() * min_eigenvalue < 1.0 else None


class IkMethod(ABC):
    """Maps a Jacobian (m, n) and an error (m,) to a joint step (n,)."""

    name: ClassVar[str] = ""

    def __init__(self, robot: Robot, settings: IkSettings):
        self.settings = settings
        self._rcond2 = settings.rcond**2
        self._inverses: dict[int, _Inverse] = {}

    def _inverse(self, A: np.ndarray, min_eigenvalue: float) -> np.ndarray | None:
        """A^-1 if `lambda_min(A) > min_eigenvalue` is certified cheaply, else None."""
        m = A.shape[0]
        inverse = self._inverses.get(m)
        if inverse is None:
            inverse = self._inverses[m] = _Inverse(m)
        return inverse(A, min_eigenvalue)

    @abstractmethod
    def step(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The joint step dq (n,) that reduces the error e (m,) to first order."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class PseudoInverse(IkMethod):
    """`dq = J^+ e`, the least-norm step (Whitney 1969)."""

    name = "pinv"

    def step(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """`J^T (J J^T)^+ e`; directions with sigma < rcond * sigma_max are dropped."""
        A = J.dot(J.T)
        A_inv = self._inverse(A, self._rcond2 * A.trace())  # trace >= lambda_max
        if A_inv is not None:
            return J.T.dot(A_inv.dot(e))
        w, U = _eigh(A)
        keep = w > self._rcond2 * w[-1]
        if not keep.all():
            w, U = w[keep], U[:, keep]
        return J.T.dot(U.dot(e.dot(U) / w))


class WeightedPseudoInverse(IkMethod):
    """`dq = W^-1 J^T (J W^-1 J^T)^-1 e`: the least `W`-norm step, `W` the inverse ranges."""

    name = "wpinv"

    def __init__(self, robot: Robot, settings: IkSettings):
        super().__init__(robot, settings)
        space = robot.space
        ranges = space.sampling_upper - space.sampling_lower  # continuous joints: 2 pi
        self.W_inv = ranges / ranges.mean()  # (n,) diagonal of W^-1; large range, large motion

    def step(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The weighted least-norm step."""
        JW = J * self.W_inv
        A = JW.dot(J.T)
        A_inv = self._inverse(A, self._rcond2 * A.trace())
        if A_inv is not None:
            return JW.T.dot(A_inv.dot(e))
        w, U = _eigh(A)
        keep = w > self._rcond2 * w[-1]
        if not keep.all():
            w, U = w[keep], U[:, keep]
        return JW.T.dot(U.dot(e.dot(U) / w))


class DampedLeastSquares(IkMethod):
    """`dq = J^T (J J^T + lambda^2 I)^-1 e`, damped only near a singularity (Chiaverini 1997).

    `lambda^2 = (1 - (sigma_min / eps)^2) lambda_max^2` when `sigma_min < eps`, else 0
    (Chiaverini 1997), times `min(1, |e|^2 / damping_error^2)`: near the target the step
    is undamped, so convergence stays quadratic even close to a singularity.
    """

    name = "dls"

    def __init__(self, robot: Robot, settings: IkSettings):
        super().__init__(robot, settings)
        self._eps2 = settings.singular_threshold**2
        self._lam2 = settings.max_damping**2
        self._err2 = settings.damping_error**2
        self._near_singular = False

    def damping(self, sigma_min2: float, e2: float) -> float:
        """lambda^2 from the smallest squared singular value and the squared error."""
        if sigma_min2 >= self._eps2:
            return 0.0
        return (1.0 - sigma_min2 / self._eps2) * self._lam2 * min(1.0, e2 / self._err2)

    def step(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The SVD form `V diag(sigma / (sigma^2 + lambda^2)) U^T e`, via the eigenvectors of JJ^T.

        Far from singularities (certified by a Cholesky bound) it is `J^T (J J^T)^-1 e`.
        """
        A = J.dot(J.T)
        if not self._near_singular:
            A_inv = self._inverse(A, self._eps2)
            if A_inv is not None:
                return J.T.dot(A_inv.dot(e))
        w, U = _eigh(A)
        # close to a singularity the next step likely is too: skip the Cholesky test then
        self._near_singular = w[0] < 4.0 * self._eps2
        lam2 = self.damping(max(w[0], 0.0), e.dot(e))
        return J.T.dot(U.dot(e.dot(U) / (w + (lam2 if lam2 > 0 else 1e-12 * w[-1]))))


class SelectivelyDampedLeastSquares(IkMethod):
    """Selectively damped least squares (Buss and Kim 2005, J. Graphics Tools 10(3)).

    For each singular triple (sigma_i, u_i, v_i): `N_i = sum_l |u_i,l|` over the task's
    blocks (position, rotation), `M_i = sigma_i^-1 sum_j |v_ji| rho_j` with `rho_j` the
    norms of column j's blocks, `gamma_i = min(1, N_i / M_i) gamma_max`; the step
    `sigma_i^-1 (u_i . e) v_i` is clamped to `gamma_i` (max-abs), the sum to `gamma_max`.
    """

    name = "sdls"

    def step(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The SDLS step."""
        w, U = _eigh(J.dot(J.T))
        if not w[0] > self._rcond2 * w[-1]:  # ascending: only the smallest may be dropped
            keep = w > self._rcond2 * w[-1]
            w, U = w[keep], U[:, keep]
        sigma = np.sqrt(w)
        V = J.T.dot(U) / sigma  # (n, r) right singular vectors
        m, n = J.shape
        blocks = m // 3  # end-effector blocks of 3 rows: position (and rotation)
        N = np.sqrt((U * U).reshape(blocks, 3, -1).sum(1)).sum(0)
        rho = np.sqrt((J * J).reshape(blocks, 3, n).sum(1)).sum(0)
        M = rho.dot(np.abs(V)) / sigma
        gmax = self.settings.sdls_max_step
        gamma = np.minimum(N / M, 1.0) * gmax
        phi = V * (e.dot(U) / sigma)  # (n, r): one column per singular direction
        peak = np.abs(phi).max(axis=0)
        phi *= np.minimum(gamma / np.maximum(peak, 1e-300), 1.0)  # a zero column stays zero
        dq = phi.sum(axis=1)
        peak = max(dq.max(), -dq.min())
        return dq * (gmax / peak) if peak > gmax else dq


METHODS: dict[str, type[IkMethod]] = {
    m.name: m
    for m in (
        PseudoInverse,
        WeightedPseudoInverse,
        DampedLeastSquares,
        SelectivelyDampedLeastSquares,
    )
}


def make_method(name: str, robot: Robot, settings: IkSettings) -> IkMethod:
    """An IK method by name; raise `IkMethodNotFound` listing the known ones."""
    if name not in METHODS:
        raise IkMethodNotFound(name, METHODS)
    return METHODS[name](robot, settings)


def as_target(target, *, position_only: bool) -> pin.SE3:
    """Normalise a target: pin.SE3, a (4, 4) transform, or a (3,) position (position-only)."""
    if isinstance(target, pin.SE3):
        return pin.SE3(target)
    try:
        a = np.asarray(target, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValue("IK target", f"not a pose or a position: {target!r}") from None
    if not np.all(np.isfinite(a)):
        raise InvalidValue("IK target", "has non-finite values")
    if a.shape == (3,):
        if not position_only:
            raise InvalidValue("IK target", "a position (3,) needs position_only=True")
        return pin.SE3(np.eye(3), a.copy())
    if a.shape != (4, 4):
        raise InvalidValue(
            "IK target", f"expected a (4, 4) transform or a (3,) position, got {a.shape}"
        )
    R = a[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise InvalidValue("IK target", "the rotation block is not a rotation matrix")
    return pin.SE3(R.copy(), a[:3, 3].copy())


@dataclass
class _KernelInputs:
    """What the compiled loop of one solver reads (`ik_kernel.solve_pose`), and its outputs."""

    chain: Chain
    bounds: np.ndarray  # (4, dof): lower, upper, sampling lower, sampling upper
    weights: np.ndarray  # (dof,) the diagonal of W^-1 (ones but for wpinv)
    fparams: np.ndarray
    iparams: np.ndarray
    state: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.uint64))
    q_out: np.ndarray = field(default_factory=lambda: np.empty(0))
    stats: np.ndarray = field(default_factory=lambda: np.zeros(6))

    @classmethod
    def of(cls, solver: IkSolver) -> _KernelInputs:
        """The kernel's arrays for a solver's robot, frame and settings."""
        robot, s = solver.robot, solver.settings
        weights = np.ones(robot.dof)
        if s.method == "wpinv":
            weights = WeightedPseudoInverse(robot, s).W_inv.copy()
        fparams = np.array(
            [
                s.tolerance**2,
                s.max_step,
                s.singular_threshold**2,
                s.max_damping**2,
                s.damping_error**2,
                s.rcond**2,
            ]
        )
        iparams = np.array(
            [
                s.max_iterations,
                s.stall_iterations,
                s.restart_candidates,
                int(s.restarts),
                s.iteration_budget if s.iteration_budget is not None else 1 << 62,
                ik_kernel.METHOD_CODES[s.method],
                3 if s.position_only else 6,
            ],
            dtype=np.int64,
        )
        space = robot.space
        bounds = np.array(
            [space.lower, space.upper, space.sampling_lower, space.sampling_upper], dtype=float
        )
        inputs = cls(Chain.of(robot, solver.frame_id), bounds, weights, fparams, iparams)
        inputs.q_out = np.empty(robot.dof)
        inputs.state[0] = np.random.default_rng(s.seed).integers(0, 1 << 63)
        _warm_up(inputs)
        return inputs


_WARM = [False]


def _warm_up(k: _KernelInputs) -> None:
    """Run the compiled loop once per process (loading it and its clock call costs ~0.5 s)."""
    if _WARM[0]:
        return
    _WARM[0] = True
    q0 = 0.5 * (k.bounds[2] + k.bounds[3])
    R, p = np.empty((3, 3)), np.empty(3)
    chain_pose(q0, k.chain.joints, k.chain.kinds, k.chain.tip, R, p)
    ip = k.iparams.copy()
    ip[ik_kernel.RESTARTS], ip[ik_kernel.BUDGET] = 1, 40  # far away: stalls, restarts, stops
    ik_kernel.solve_pose(
        k.chain.joints,
        k.chain.kinds,
        k.chain.tip,
        R,
        p + 100.0,
        k.bounds,
        k.weights,
        q0,
        k.fparams,
        ip,
        k.state.copy(),
        time.perf_counter() + 1.0,
        np.empty_like(q0),
        np.zeros(6),
    )


@dataclass
class _Search:
    """The state of one `IkSolver.solve` call: the iterate, the best so far, the counters."""

    q: np.ndarray  # never changed in place: a reference is enough
    best_q: np.ndarray
    best_e2: float = np.inf
    attempt_best: float = np.inf
    limited: bool = False  # some joint was stopped at a limit by the last step
    free: np.ndarray | None = None  # joints not held at a limit, while `limited`
    iterations: int = 0
    restarts: int = 0
    k: int = 0  # iterations of this attempt
    since: int = 0  # iterations since the last 10 % drop of |e|
    solved: bool = False


class IkSolver:
    """Solves IK for one frame of one robot; preallocates what the inner loop needs.

    `solve(target, q_seed)` runs the method named in the settings from `q_seed`
    (default: the middle of the joint ranges), then random restarts while the time
    budget lasts. The restart sampler is seeded once per solver (`settings.seed`).
    The solver owns its `Kinematics` (its own Pinocchio data).
    """

    def __init__(
        self, robot: Robot, frame: str | int | None = None, settings: IkSettings | None = None
    ):
        self.robot = robot
        self.settings = settings or IkSettings()
        frame = robot.tip_frame if frame is None else frame
        self.frame_id = frame if isinstance(frame, int) else robot.frame_id(frame)
        self.frame = robot.model.frames[self.frame_id].name
        self.method = make_method(self.settings.method, robot, self.settings)
        self.rng = np.random.default_rng(self.settings.seed)
        self.kin = Kinematics(robot)
        self.rows = slice(0, 3) if self.settings.position_only else slice(0, 6)
        self._lower = robot.space.lower.copy()
        self._upper = robot.space.upper.copy()
        self._neutral = robot.space.neutral()
        self._kernel: _KernelInputs | None = None
        if self.settings.compiled and self.settings.method in ik_kernel.METHOD_CODES:
            self._kernel = _KernelInputs.of(self)

    def __repr__(self) -> str:
        return (
            f"IkSolver({self.robot.name!r}, frame={self.frame!r}, method={self.settings.method!r})"
        )

    def _restart_seed(self, rng: np.random.Generator, T: pin.SE3) -> np.ndarray:
        """The uniform sample of least error among `restart_candidates` (one FK each)."""
        space = self.robot.space
        n = self.settings.restart_candidates
        if n == 1:
            return space.random_configuration(rng)
        candidates = rng.uniform(space.sampling_lower, space.sampling_upper, (n, space.dof))
        q_pin = space.q_pin
        model, data, fid = self.kin.model, self.kin.data, self.frame_id
        self.kin.invalidate()
        best, best_e2 = 0, np.inf
        for i in range(n):
            pin.forwardKinematics(model, data, q_pin(candidates[i]))
            M = pin.updateFramePlacement(model, data, fid)
            e = (
                M.actInv(T.translation)
                if self.settings.position_only
                else pin.log6(M.actInv(T)).vector
            )
            e2 = e.dot(e)
            if e2 < best_e2:
                best, best_e2 = i, e2
        return candidates[best]

    def error(self, q: np.ndarray, target: pin.SE3) -> np.ndarray:
        """The error vector e(q) (6,) or (3,) this solver drives to zero."""
        self.kin.update(q)
        M = self.kin.placement(self.frame_id)
        if self.settings.position_only:
            return M.actInv(target.translation)
        return pin.log6(M.actInv(target)).vector

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The task Jacobian (6 or 3, dof) of `error`: the frame's local Jacobian rows."""
        self.kin.update(q)
        return self.kin.jacobian(self.frame_id, _LOCAL)[self.rows]

    def correct(self, q: np.ndarray, target: pin.SE3, iterations: int) -> np.ndarray | None:
        """Newton steps from q back onto the target (`linalg.newton_correction`), in limits.

        Returns the corrected configuration, or None if the error does not fall below the
        tolerance within `iterations` steps.
        """
        x = np.array(q, dtype=float)
        ok = newton_correction(
            x,
            lambda y: -self.error(y, target),
            self.jacobian,
            tolerance=self.settings.tolerance,
            max_iterations=iterations,
            lower=self._lower,
            upper=self._upper,
            stall=None,
        )
        return x if ok else None

    def solve(
        self, target, q_seed: np.ndarray | None = None, *, rng: np.random.Generator | None = None
    ) -> IkResult:
        """Solve for a target pose (pin.SE3 or (4, 4)) or, position-only, a point (3,)."""
        if self._kernel is not None:
            return self._solve_compiled(target, q_seed, rng)
        s = self.settings
        t0 = time.perf_counter()
        deadline = t0 + s.time_budget
        T = as_target(target, position_only=s.position_only)
        rng = self.rng if rng is None else rng
        if q_seed is None:
            q = self._neutral
        else:
            q = self.robot.space.as_configuration(q_seed, "IK seed")
            q = np.clip(q, self._lower, self._upper)
        search = _Search(q=q, best_q=q)
        budget = s.iteration_budget if s.iteration_budget is not None else 1 << 62
        tol2 = s.tolerance**2
        while True:
            e = self._evaluate(search, T)
            e2 = e.dot(e)
            if e2 < tol2:
                search.solved = True
                break
            if search.k > s.max_iterations or search.since >= s.stall_iterations:
                stop = time.perf_counter() > deadline or search.iterations >= budget
                if not s.restarts or stop:
                    break
                self._restart(search, rng, T)
                continue
            if search.iterations >= budget or time.perf_counter() > deadline:
                break
            search.q = self._step(search, e)
        return self._result(search, T, time.perf_counter() - t0)

    def solve_many(
        self, targets, q_seed: np.ndarray | None = None, *, rng: np.random.Generator | None = None
    ) -> list[IkResult]:
        """One `solve` per target, in order: a list of poses, an (N, 4, 4) or (N, 3) array."""
        if isinstance(targets, np.ndarray) and targets.ndim in (2, 3):
            targets = list(targets)
        return [self.solve(T, q_seed, rng=rng) for T in targets]

    def _solve_compiled(self, target, q_seed, rng: np.random.Generator | None) -> IkResult:
        """The whole loop in one compiled call (`ik_kernel.solve_pose`).

        The Python side only checks the inputs: a call costs a few microseconds more
        than its iterations.
        """
        t0 = time.perf_counter()
        k = self._kernel
        assert k is not None
        if type(target) is not pin.SE3:
            target = as_target(target, position_only=self.settings.position_only)
        # C-contiguous float64, the layout the kernel is compiled (and warmed up) for
        Rt = np.ascontiguousarray(target.rotation)
        pt = np.ascontiguousarray(target.translation)
        if q_seed is None:
            q0 = self._neutral
        else:
            q0 = np.array(q_seed, dtype=float)  # contiguous, writeable: the compiled layout
            if q0.shape != (self.robot.dof,):
                q0 = self.robot.space.as_configuration(q_seed, "IK seed")  # raises, naming it
        if rng is not None:
            k.state[0] = rng.integers(0, 1 << 63)
        stats = k.stats
        ik_kernel.solve_pose(
            k.chain.joints,
            k.chain.kinds,
            k.chain.tip,
            Rt,
            pt,
            k.bounds,
            k.weights,
            q0,
            k.fparams,
            k.iparams,
            k.state,
            t0 + self.settings.time_budget,
            k.q_out,
            stats,
        )
        if stats[0] < 0.0:
            self.robot.space.as_configuration(q_seed, "IK seed")  # raises: not finite
        return IkResult(
            q=k.q_out.copy(),
            solved=stats[0] > 0.0,
            error=math.sqrt(stats[3]),
            iterations=int(stats[1]),
            restarts=int(stats[2]),
            time=time.perf_counter() - t0,
            method=self.settings.method,
            position_error=float(stats[4]),
            rotation_error=float(stats[5]),
        )

    def _evaluate(self, search: _Search, T: pin.SE3) -> np.ndarray:
        """FK and Jacobians at the iterate; the error; the bookkeeping of best and stall."""
        kin, fid = self.kin, self.frame_id
        kin.invalidate()  # the hot loop writes the data itself (one frame placement, not all)
        pin.computeJointJacobians(kin.model, kin.data, self.robot.space.q_pin(search.q))
        M = pin.updateFramePlacement(kin.model, kin.data, fid)
        e = M.actInv(T.translation) if self.settings.position_only else pin.log6(M.actInv(T)).vector
        e2 = e.dot(e)
        search.iterations += 1
        search.k += 1
        if e2 < search.best_e2:
            search.best_q, search.best_e2 = search.q, e2
        if e2 < 0.81 * search.attempt_best:
            search.attempt_best, search.since = e2, 0
        else:
            search.since += 1
        return e

    def _restart(self, search: _Search, rng: np.random.Generator, T: pin.SE3) -> None:
        """A new attempt from the best of a few random configurations."""
        search.q = self._restart_seed(rng, T)
        search.limited = False
        search.k = search.since = 0
        search.attempt_best = np.inf
        search.restarts += 1

    def _step(self, search: _Search, e: np.ndarray) -> np.ndarray:
        """The next iterate: the method's step, capped, with joint limits by an active set."""
        q, lo, hi = search.q, self._lower, self._upper
        step, max_step = self.method.step, self.settings.max_step
        J = pin.getFrameJacobian(self.kin.model, self.kin.data, self.frame_id, _LOCAL)
        if self.settings.position_only:
            J = J[:3]
        free = search.free
        if search.limited:
            # joints resting on a limit that the error pulls outward stay there (active set)
            g = J.T.dot(e)  # -grad |e|^2 / 2: the direction that reduces the error
            held = np.subtract(q >= hi, q <= lo, dtype=float) * g > 0.0  # pulled outward
            if held.any():
                free = ~held
                dq = step(J * free, e)
            else:
                search.limited = False
                dq = step(J, e)
        else:
            dq = step(J, e)
        peak = np.abs(dq).max()
        if peak > max_step:
            dq *= max_step / peak
        qn = q + dq
        out = (qn < lo) | (qn > hi)
        if out.any():
            # the joints this step pushes past a limit stop there; the others take the rest
            np.minimum(np.maximum(qn, lo, out=qn), hi, out=qn)
            fixed = (qn - q) * out
            free = ~out if not search.limited else ~out & free
            dq = step(J * free, e - J.dot(fixed))
            peak = np.abs(dq).max()
            if peak > max_step:
                dq *= max_step / peak
            qn = q + fixed + dq * free
            np.minimum(np.maximum(qn, lo, out=qn), hi, out=qn)
            search.limited = True
        search.free = free
        return qn

    def _result(self, search: _Search, T: pin.SE3, elapsed: float) -> IkResult:
        q_out = self.robot.space.wrap(search.best_q).copy()
        e = self.error(q_out, T)
        return IkResult(
            q=q_out,
            solved=search.solved,
            error=float(np.sqrt(search.best_e2)),
            iterations=search.iterations,
            restarts=search.restarts,
            time=elapsed,
            method=self.settings.method,
            position_error=float(np.linalg.norm(e[:3])),
            rotation_error=0.0 if self.settings.position_only else float(np.linalg.norm(e[3:])),
        )


def solve_ik(
    robot: Robot,
    target,
    frame: str | int | None = None,
    q_seed: np.ndarray | None = None,
    settings: IkSettings | None = None,
    **overrides,
) -> IkResult:
    """One IK call: `solve_ik(robot, T_world_target, "panda_link8", method="sdls")`.

    Keyword overrides replace fields of `settings` (e.g. `tolerance=1e-6`).
    """
    settings = replace(settings or IkSettings(), **overrides) if overrides else settings
    return IkSolver(robot, frame, settings).solve(target, q_seed)


__all__ = [
    "METHODS",
    "DampedLeastSquares",
    "IkMethod",
    "IkResult",
    "IkSettings",
    "IkSolver",
    "PseudoInverse",
    "SelectivelyDampedLeastSquares",
    "WeightedPseudoInverse",
    "as_target",
    "make_method",
    "solve_ik",
]
