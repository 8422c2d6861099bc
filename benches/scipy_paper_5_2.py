#!/usr/bin/env python3
"""SciPy baseline for shoal's ideal run of scenario paper-5-2 (scenarios/paper-5-2.toml).

Run (from the repository root, after `pip install -r benches/requirements.txt`):

    python3 benches/scipy_paper_5_2.py

Optional: `--repeats N` (default 5).  Prints one JSON line on stdout.

Problem (crates/shoal-law/src/law.rs, barrier.rs; crates/shoal-sim/src/run.rs):
five vehicles in 3-D, dx_i/dt = u_i with

    u_i = -(w_p/w_c) sum_j a_ij (x_i - x_j) - grad m(x_i) / (2 w_c^2),

w_p = 0.8, w_c = 4, ring graph 1-2-3-4-5-1 with unit weights, three obstacles
(centre, r, R).  Per obstacle, with d^2 = |x - O|^2: grad m = 0 if d^2 > R^2, else
grad m = -4 (R^2 - r^2)(R^2 - d^2) / (d^2 - r^2)^3 (x - O).  As in shoal, three cost
integrals ride along as extra state components:
    J1' = w_c^2 |U|^2,  J2' = w_p^2 |(L (x) I) X|^2,
    J3' = h = sum_i [ (w_p/w_c) grad m(x_i).((L (x) I) X)_i + |grad m(x_i)|^2 / (4 w_c^2) ].
State length 5*3 + 3 = 18, integrated with solve_ivp(method="RK45") (Dormand-Prince 5(4),
the same pair as shoal's dopri5) at rtol = atol = 1e-10 over t in [0, 80] s.

Fairness note: this baseline does LESS work than shoal.  Here there is no dense output and
no events, while shoal additionally locates the zone-boundary events (a vehicle entering
or leaving an obstacle's reaction zone), restarts the stepper there, and samples output at
10 Hz.  The comparison therefore slightly favours SciPy.  The right-hand side is a
reasonable vectorised NumPy implementation (dense 5x5 Laplacian product, broadcasting
over vehicles x obstacles), not a deliberately slow one.
"""

import argparse
import json
import platform
import statistics
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

W_P = 0.8
W_C = 4.0
KP = W_P / W_C  # consensus gain w_p / w_c
KA = 0.5 / (W_C * W_C)  # avoidance gain 1 / (2 w_c^2)
T_END = 80.0
RTOL = 1e-10
ATOL = 1e-10

X0 = np.array(
    [
        [1.0, 2.0, 3.0],
        [30.0, 30.0, 30.0],
        [2.0, 14.0, 0.0],
        [15.0, 30.0, 25.0],
        [30.0, 18.0, 20.0],
    ]
)
N = X0.shape[0]

# Obstacles: centre, collision radius r, diagnostic (reaction) radius R.
CENTRES = np.array([[23.0, 24.0, 22.0], [14.0, 17.0, 20.0], [7.0, 7.0, 7.0]])
R_SMALL = np.array([0.7, 0.5, 1.0])
R_BIG = np.array([1.5, 1.0, 2.5])
R2 = R_SMALL**2
BIG_R2 = R_BIG**2

# Ring 1-2-3-4-5-1, unit weights: L = D - A.
A = np.zeros((N, N))
for i in range(N):
    j = (i + 1) % N
    A[i, j] = A[j, i] = 1.0
L = np.diag(A.sum(axis=1)) - A


def grad_m(x):
    """Sum over obstacles of grad m at each row of x (shape (N, 3))."""
    dx = x[:, None, :] - CENTRES[None, :, :]  # (N, K, 3)
    d2 = np.einsum("nkc,nkc->nk", dx, dx)  # (N, K)
    inside = d2 <= BIG_R2  # reaction zone (grad m = 0 outside)
    den = d2 - R2
    if np.any(inside & (den <= 0.0)):
        raise RuntimeError("a vehicle is inside a collision zone")
    num = BIG_R2 - d2
    with np.errstate(divide="ignore", invalid="ignore"):
        coef = np.where(inside, -4.0 * (BIG_R2 - R2) * num / den**3, 0.0)
    return np.einsum("nk,nkc->nc", coef, dx)


def rhs(_t, y):
    x = y[: 3 * N].reshape(N, 3)
    lx = L @ x
    g = grad_m(x)
    u = -KP * lx - KA * g
    dy = np.empty(3 * N + 3)
    dy[: 3 * N] = u.ravel()
    dy[3 * N] = W_C * W_C * np.vdot(u, u)  # J1' = w_c^2 |U|^2
    dy[3 * N + 1] = W_P * W_P * np.vdot(lx, lx)  # J2' = w_p^2 |(L (x) I) X|^2
    dy[3 * N + 2] = KP * np.vdot(g, lx) + np.vdot(g, g) / (4.0 * W_C * W_C)  # J3' = h
    return dy


def solve():
    y0 = np.concatenate([X0.ravel(), np.zeros(3)])
    return solve_ivp(
        rhs,
        (0.0, T_END),
        y0,
        method="RK45",
        rtol=RTOL,
        atol=ATOL,
        dense_output=False,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    solve()  # warm-up (imports, caches); not timed
    walls = []
    sol = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        sol = solve()
        walls.append(time.perf_counter() - t0)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")

    y_end = sol.y[:, -1]
    x_end = y_end[: 3 * N].reshape(N, 3)
    out = {
        "solver": "scipy.integrate.solve_ivp RK45",
        "rtol": RTOL,
        "atol": ATOL,
        "t_end": float(sol.t[-1]),
        "repeats": args.repeats,
        "wall_s_median": statistics.median(walls),
        "wall_s_all": walls,
        "nfev": int(sol.nfev),
        "n_steps": int(len(sol.t) - 1),  # accepted steps
        "consensus_point": [float(v) for v in x_end.mean(axis=0)],
        "spread_m": float(np.max(np.linalg.norm(x_end - x_end.mean(axis=0), axis=1))),
        "costs_J1_J2_J3": [float(v) for v in y_end[3 * N :]],
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
