"""Relaxation method of Das et al. (2003) Sec. IV.B (Press et al., Numerical Recipes Sec. 17.3).

The N = 12 ODEs of Y = [X_1..6, lambda_1..6] (Eqs. 15, 21 with u from Eq. 22) become
finite-difference equations on the mesh (M points, step h),

    Y_k = exp(J h) Y_k-1 + Gamma_c + Gamma_B (u_k-1 + u_k) / 2,

exact for the linear part (J = blockdiag(A, -A^T)) and trapezoidal in the input. With
the boundary conditions X(0) = X0 and lambda(t_f) = F X(t_f) there are M N equations in
M N unknowns.
Newton's method linearises them; the Jacobian is block-banded (each interval couples only
two neighbouring mesh points). By default its structure is used further ("condensed"):
the interval blocks are block-diagonal (the costates do not see the states) and the input
couples the states to lambda_6 only, so the Newton step is two linear recurrences with
constant matrices, the costates backward from their 3 unknown end values and the states
forward, each solved as a prefix scan by doubling (log2 M vectorised steps), and a 3 x 3
solve of the end condition. It is exact; where the recurrence matrices grow too much over
the mesh (modes far from stable) the band-matrix LU (LAPACK gbsv, "banded") is used
instead, never a dense MN x MN matrix. After each iteration the error measure of
Sec. IV.B, err = sum |dY(j, k)| / scalv(j) / (M N), decides convergence.

A hard switch makes Newton cycle (the input jumps between mesh points from one iteration
to the next); the switch is therefore smoothed, u = eta (1 - tanh((lambda_6 - lambda_s) / w)) / 2,
and sharpened step by step (w decreasing), each solve starting from the previous one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_banded

from pipeline.hotair.linear import (
    LAMBDA6,
    N_DYN,
    BVPSolution,
    LinearProblem,
    burner_input_w,
    costates_on_mesh,
    fly_linear,
    switch_times_from_mesh,
)

N_EQ = 2 * N_DYN
"""Unknowns per mesh point."""
MAX_CONDENSED_GROWTH = 1e8
"""Largest entry of exp(A h)^k and exp(A^T h)^k over the mesh for the condensed solve [-]."""
DEFAULT_WIDTHS = (0.1, 0.01, 1e-3, 1e-4, 1e-5)
"""Smoothing widths of the switch, as fractions of |lambda_6 switching value|. lambda_6 stays
within 0.05 of the switching value for ~100 s in the Sec. V case, so the last must be tiny."""


@dataclass(frozen=True)
class RelaxationSolution(BVPSolution):
    """A relaxation solution with its Newton history."""

    err_history: tuple[float, ...] = ()
    """Sec. IV.B error measure after each Newton iteration."""
    final_width: float = 0.0
    """Smoothing width of lambda_6 of the last converged solve."""


def _pattern(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of every Jacobian entry (dense 12 x 12 blocks in the intervals)."""
    n = N_EQ
    rows0 = np.arange(N_DYN)
    cols0 = np.arange(N_DYN)
    k = np.arange(1, m)[:, None, None]
    i = np.arange(n)[None, :, None]
    j = np.arange(2 * n)[None, None, :]
    rows_int = np.broadcast_to(N_DYN + n * (k - 1) + i, (m - 1, n, 2 * n))
    cols_int = np.broadcast_to(n * (k - 1) + j, (m - 1, n, 2 * n))
    last = N_DYN + n * (m - 1)
    rows_f = np.concatenate([last + np.arange(N_DYN), last + np.arange(3)])
    cols_f = np.concatenate([n * (m - 1) + N_DYN + np.arange(N_DYN), n * (m - 1) + np.arange(3)])
    rows = np.concatenate([rows0, rows_int.ravel(), rows_f])
    cols = np.concatenate([cols0, cols_int.ravel(), cols_f])
    return rows, cols


class _FiniteDifferences:
    """Residuals and Jacobian of the finite-difference equations for one problem."""

    def __init__(self, problem: LinearProblem):
        self.p = problem
        self.m = len(problem.t_s)
        self.h = problem.mesh_step_s
        n = N_EQ
        aug = np.zeros((n + 2, n + 2))
        aug[:n, :n] = problem.system_matrix()
        aug[:N_DYN, n] = problem.forcing
        aug[:N_DYN, n + 1] = problem.b[:N_DYN]
        e = expm(aug * self.h)
        self.phi = e[:n, :n]
        """exp(J h): the homogeneous part of each interval, exact."""
        self.gamma_c = e[:n, n]
        """int_0^h exp(J s) ds c: the constant forcing of x7..x9, exact."""
        self.gamma_b = e[:n, n + 1]
        """int_0^h exp(J s) ds B: weight of the interval's mean input."""
        self.rows, self.cols = _pattern(self.m)
        self.lower = int(np.max(self.rows - self.cols))
        self.upper = int(np.max(self.cols - self.rows))
        self.state_powers = _doubling_powers(self.phi[:N_DYN, :N_DYN], self.m)
        """exp(A h)^(2^d), d = 0, 1, ...: the states forward."""
        self.costate_powers = _doubling_powers(expm(problem.a_dyn.T * self.h), self.m)
        """exp(A^T h)^(2^d): the costates backward, lambda_k-1 = exp(A^T h) lambda_k."""
        growth = max(np.abs(p[-1] @ p[-1]).max() for p in (self.state_powers, self.costate_powers))
        self.condensable = bool(growth < MAX_CONDENSED_GROWTH)
        """E^(2^d) with 2^d >= M - 1 stays below MAX_CONDENSED_GROWTH for both recurrences."""

    def residual(self, y, width):
        u, du = burner_input_w(y[:, LAMBDA6], self.p, width)
        e0 = y[0, :N_DYN] - self.p.x0[:N_DYN]
        ek = (
            y[1:]
            - y[:-1] @ self.phi.T
            - self.gamma_c
            - 0.5 * (u[1:] + u[:-1])[:, None] * self.gamma_b
        )
        ef = np.concatenate([y[-1, N_DYN : N_DYN + 3] - y[-1, :3], y[-1, N_DYN + 3 :]])
        return np.concatenate([e0, ek.ravel(), ef]), du

    def merit(self, e, scalv) -> float:
        """Mean residual scaled by the typical size of the variable each equation advances."""
        scale = np.concatenate([scalv[:N_DYN], np.tile(scalv, self.m - 1), scalv[N_DYN:]])
        return float(np.mean(np.abs(e) / scale))

    def jacobian_values(self, du):
        """Values in the order of ``_pattern``: d(E)/d(Y)."""
        n = N_EQ
        du_block = 0.5 * du[:, None, None] * np.outer(self.gamma_b, np.eye(n)[LAMBDA6])[None]
        left = -self.phi[None] - du_block[:-1]
        right = np.eye(n)[None] - du_block[1:]
        blocks = np.concatenate([left, right], axis=2)
        return np.concatenate([np.ones(N_DYN), blocks.ravel(), np.ones(N_DYN), -np.ones(3)])

    def condensed_solve(self, du, rhs):
        """The Newton step J dY = rhs by the two recurrences (module docstring), (M N,)."""
        m = self.m
        r0, rf = rhs[:N_DYN], rhs[-N_DYN:]
        rk = rhs[N_DYN:-N_DYN].reshape(m - 1, N_EQ)
        # costates, last point first: dlambda = [c, 1] @ L with c = dlambda_1..3(t_f) unknown
        back = np.zeros((m, 4, N_DYN))
        back[0, :3, :3] = np.eye(3)
        back[0, 3, 3:] = rf[3:]
        back[1:, 3] = -(rk[::-1, N_DYN:] @ self.costate_powers[0].T)
        lam = _prefix_scan(self.costate_powers, back)[::-1]
        # states forward, driven by the input's response to dlambda_6 (trapezoidal in u)
        l6 = lam[:, :, LAMBDA6 - N_DYN]
        drive = 0.5 * (du[:-1, None] * l6[:-1] + du[1:, None] * l6[1:])
        fwd = np.zeros((m, 4, N_DYN))
        fwd[0, 3] = r0
        fwd[1:] = drive[:, :, None] * self.gamma_b[None, None, :N_DYN]
        fwd[1:, 3] += rk[:, :N_DYN]
        x = _prefix_scan(self.state_powers, fwd)
        # end condition lambda_1..3(t_f) - x_1..3(t_f) = rf[:3]
        c = np.linalg.solve(np.eye(3) - x[-1, :3, :3].T, rf[:3] + x[-1, 3, :3])
        coef = np.append(c, 1.0)
        return np.concatenate([coef @ x, coef @ lam], axis=1).ravel()

    def solve(self, du, rhs, linear_solver: str):
        if linear_solver == "condensed" and self.condensable:
            return self.condensed_solve(du, rhs)
        values = self.jacobian_values(du)
        size = self.m * N_EQ
        if linear_solver in ("banded", "condensed"):
            ab = np.zeros((self.lower + self.upper + 1, size))
            ab[self.upper + self.rows - self.cols, self.cols] = values
            return solve_banded((self.lower, self.upper), ab, rhs, check_finite=False)
        import scipy.sparse as sp  # the sparse and dense baselines only
        from scipy.sparse.linalg import spsolve

        mat = sp.csc_matrix((values, (self.rows, self.cols)), shape=(size, size))
        if linear_solver == "sparse":
            return spsolve(mat, rhs)
        if linear_solver == "dense":  # the baseline the benchmark compares against
            return np.linalg.solve(mat.toarray(), rhs)
        raise ValueError(
            f"linear_solver: expected condensed, banded, sparse or dense, got {linear_solver!r}"
        )


def _doubling_powers(e: np.ndarray, m: int) -> list[np.ndarray]:
    """[E, E^2, E^4, ...] up to the largest power of two below m (by squaring)."""
    powers = [e]
    while 2 ** len(powers) < m:
        powers.append(powers[-1] @ powers[-1])
    return powers


def _prefix_scan(powers, w: np.ndarray) -> np.ndarray:
    """z_k = E z_k-1 + w_k with z_0 = w_0 for every k, by doubling: w (M, c, n) in place
    (c vectors of n per point: z_k[i] for each i).

    After step d, w_k = sum of E^(k-j) w_j over the 2^(d+1) last j <= k (Hillis-Steele).
    """
    m, c, n = w.shape
    shift = 1
    for pw in powers:
        w[shift:] += (w[:-shift].reshape(-1, n) @ pw.T).reshape(m - shift, c, n)
        shift *= 2
    return w


def initial_guess(problem: LinearProblem) -> np.ndarray:
    """Burner off: states of Eq. (15) and costates of Eq. (21) from that end point, (M, 12)."""
    x = fly_linear(problem, [])
    return np.concatenate([x, costates_on_mesh(problem, x[-1, :3])], axis=1)


def solve_relaxation(
    problem: LinearProblem,
    *,
    tol: float = 1e-8,
    widths=DEFAULT_WIDTHS,
    max_newton: int = 40,
    linear_solver: str = "condensed",
    guess: np.ndarray | None = None,
) -> RelaxationSolution:
    """Solve the boundary-value problem by relaxation with a sharpened smoothed switch.

    tol: convergence threshold of err (Sec. IV.B); a Newton step is halved until the scaled
    residual decreases; linear_solver: "condensed" (default; "banded" where it does not
    apply), "banded", "sparse" or "dense": the same Newton step by other linear algebra.
    """
    fd = _FiniteDifferences(problem)
    y = initial_guess(problem) if guess is None else np.array(guess, dtype=np.float64)
    scalv = np.maximum(np.max(np.abs(y), axis=0), 1.0)  # typical sizes (Sec. IV.B)
    history: list[float] = []
    converged = False
    last_width = 0.0
    y_ok = y
    for frac in widths:
        width = frac * abs(problem.lambda6_switch)
        ok = False
        e, du = fd.residual(y, width)
        merit = fd.merit(e, scalv)
        for _ in range(max_newton):
            dy = fd.solve(du, -e, linear_solver).reshape(y.shape)
            err = float(np.mean(np.abs(dy) / scalv))
            history.append(err)
            alpha = 1.0
            while True:  # backtrack until the scaled residual decreases
                cand = y + alpha * dy
                e_c, du_c = fd.residual(cand, width)
                merit_c = fd.merit(e_c, scalv)
                if merit_c < merit or alpha < 1e-3:
                    break
                alpha *= 0.5
            y, e, du, merit = cand, e_c, du_c, merit_c
            if err < tol:
                ok = True
                break
        if not ok:  # keep the sharpest converged solution
            y = y_ok if converged else y
            break
        converged, last_width, y_ok = True, width, y.copy()
    t = problem.t_s
    return RelaxationSolution(
        t_s=t,
        states=y[:, :N_DYN],
        costates=y[:, N_DYN:],
        switch_times_s=switch_times_from_mesh(t, y[:, LAMBDA6], problem.lambda6_switch),
        iterations=len(history),
        converged=converged,
        method="relaxation",
        err_history=tuple(history),
        final_width=last_width,
    )
