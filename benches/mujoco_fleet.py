#!/usr/bin/env python3
"""MuJoCo + NumPy baseline for shoal's rigid co-simulation step (crates/shoal-plant/src/plant.rs,
autopilot.rs, hydro.rs; crates/shoal-sim/src/run/rigid.rs), timed per physics step.

Run (from the repository root, after `pip install -r benches/requirements.txt`):

    python3 benches/mujoco_fleet.py

Options: `--n N` (one fleet size; default: all of 5, 100, 1000, 10000) and `--steps S` (timed
physics steps; default 2000 for N <= 100, 400 for N = 1000, 100 for N = 10000; a warm-up of
S/10 steps, at least 10, runs first).  Prints one JSON line per N on stdout:
{"n", "steps", "us_per_step", "vehicle_steps_per_s", "mj_step_fraction", "numpy_fraction",
"mj_step_us_per_step", "numpy_us_per_step", "mujoco", "numpy", "python", "OPENBLAS_CORETYPE",
"OPENBLAS_L2_SIZE"} (the last two: those environment variables, null when unset; nothing here
calls BLAS, but they are recorded so runs can be compared).  The NumPy part includes the
consensus ticks.

The job, per physics step (200 Hz, dt = 0.005 s), for N BlueROV2-Heavy-like vehicles:

* Each vehicle is a MuJoCo free body (`freejoint`) with a box geom of half-extents
  (0.2285, 0.2875, 0.127) m, mass 13.5 kg, diagonal inertia (0.26, 0.23, 0.37) kg m^2, CoM at
  the body origin.  MuJoCo's gravity is off (weight and buoyancy are applied below) and contacts
  are disabled (flag contact="disable", contype = conaffinity = 0): shoal's fleet benchmark has
  no contacts either.  The other stages this job does not use are switched off too (constraint,
  spring, damper, actuation, sensor, eulerdamp: ~15 % off mj_step at 10^3-10^4 bodies, the same
  trajectory to the bit), so MuJoCo does only what the job needs.  Vehicles start level,
  heading 0, at rest on a cubic grid 10 m apart, numbered row-major (so the ring's first
  command is zero for a vehicle inside a grid row; no cost here depends on the values).
  Integrator: MuJoCo's default semi-implicit Euler, one mj_step per physics step (shoal:
  rapier, one substep of symplectic Euler).
* Every physics step, vectorised over all vehicles with NumPy, a body-frame wrench is formed
  and written to data.xfrc_applied (world-frame force and torque at the CoM).  The NumPy code
  works on (3, N) / (6, N) structure-of-arrays buffers (broadcasting a (N, 6) array against a
  (6,) row runs ~3x slower at N = 10^4 than the same work along rows of length N), so MuJoCo's
  (N, 7) qpos and (N, 6) qvel are transposed on the way in and the wrench on the way out; that
  copying is counted in the NumPy time.
    - PD velocity autopilot (shoal's autopilot.rs, gains velocity_p = 2, attitude_p = 16,
      attitude_d = 8): desired body accel a = 2 (v_cmd_body - v_body);
      tau_lin = (m + m_A) a + D_lin(v_cmd_body) - g_lin;
      tau_ang = (I + A)(16 e_rot - 8 w_body) + D_ang(w_body) - g_ang, where e_rot is twice the
      vector part of q^-1 (x) q_target (q_target = level at the initial heading; sign chosen so
      its scalar part is >= 0), the small-angle form of shoal's scaled_axis().  The angular
      drag feed-forward and restoring-moment compensation are in shoal's autopilot, so they are
      here too.  Shoal's derivative term on the measured body acceleration (velocity_d = 0.05)
      is left out.
    - Hydrodynamics (Fossen, body frame, no current): F = tau + g(eta) - D(nu) nu, with
      D(nu) nu = (d_lin + d_quad |nu|) nu per axis, d_lin = (13.7, 0, 33.0, 0, 0.8, 0),
      d_quad = (141, 217, 190, 1.19, 0.47, 1.5); g(eta): weight m g at the CG and buoyancy
      rho g Vol at the centre of buoyancy (0, 0, 0.01) m (z up), rho = 1025, g = 9.81,
      Vol = 0.0134 m^3.
    - Added mass A = (6.36, 7.12, 18.68, 0.189, 0.135, 0.222), as in shoal, by scaling:
      nu_dot = F / (M_RB + M_A) per axis, and MuJoCo is given M_RB nu_dot, i.e. the applied
      body force is m/(m + m_A) F per linear axis and I/(I + A) F per angular axis.
      SIMPLIFICATION against shoal's hydro.rs: no Coriolis/centripetal terms C_RB(nu) nu and
      C_A(nu_r) nu_r, no omega x v transport term when mapping nu_dot to the world frame, and
      explicit rather than linearised-implicit damping (shoal divides by M + dt dD/dnu).
      MuJoCo does add the rigid-body gyroscopic term w x I w itself (rapier's is turned off in
      shoal, whose force model carries it instead).
    - NOT DONE HERE: thrusters and allocation.  Shoal's per-step cost also includes, per
      vehicle, the 8-thruster allocation of the desired wrench (with direction-keeping
      saturation), a first-order thrust lag and the thrust-to-wrench map; this baseline applies
      the desired wrench directly.  The comparison therefore slightly favours MuJoCo.
* Every 20th physics step (the 10 Hz control tick), the consensus law on the ring graph
  (vehicle i with i - 1 and i + 1 mod N, unit weights, no obstacles, no offsets):
  u_i = -(w_p / w_c) sum_j (x_i - x_j), w_p = 0.8, w_c = 4, clipped to 0.6 m/s in norm keeping
  its direction, held until the next tick as the world-frame velocity command.

Timing: time.perf_counter around the whole loop of S physics steps (consensus ticks included)
gives us_per_step; a second run of S steps from where the first ended, with perf_counter
around the NumPy part and around mj_step separately, gives the split (its fractions are of the
sum of the two parts; the timer overhead is the remainder and is not counted in either).  Both
the per-step work and MuJoCo's cost are independent of the state here (no contacts, no
branches), and there is no randomness: the run is deterministic.
"""

import argparse
import json
import math
import os
import platform
import sys
import time

import mujoco
import numpy as np

DT = 0.005  # physics step, s (200 Hz)
STEPS_PER_TICK = 20  # control at 10 Hz
SPACING = 10.0  # grid spacing, m

HALF_EXTENTS = (0.2285, 0.2875, 0.127)
MASS = 13.5
INERTIA = np.array([0.26, 0.23, 0.37])
ADDED = np.array([6.36, 7.12, 18.68, 0.189, 0.135, 0.222])
D_LIN = np.array([13.7, 0.0, 33.0, 0.0, 0.8, 0.0])
D_QUAD = np.array([141.0, 217.0, 190.0, 1.19, 0.47, 1.5])
RHO = 1025.0
G = 9.81
VOLUME = 0.0134
ZB = 0.01  # centre of buoyancy above the CG, m

VEL_P = 2.0
ATT_P = 16.0
ATT_D = 8.0
W_P = 0.8
W_C = 4.0
SPEED_LIMIT = 0.6

WEIGHT = MASS * G
BUOYANCY = RHO * G * VOLUME
M_RB = np.array([MASS, MASS, MASS, *INERTIA])
M_EFF = M_RB + ADDED  # rigid-body plus added mass, per axis
SCALE = M_RB / M_EFF  # what MuJoCo must be given, per unit of Fossen force
# As (6, 1) columns, to broadcast along the vehicles.
M_EFF_C, SCALE_C, D_LIN_C, D_QUAD_C = (a.reshape(6, 1) for a in (M_EFF, SCALE, D_LIN, D_QUAD))

DEFAULT_NS = (5, 100, 1000, 10000)


def default_steps(n):
    return 2000 if n <= 100 else 400 if n <= 1000 else 100


def grid_positions(n):
    """First n points of a cubic grid, SPACING apart, row-major (x fastest)."""
    side = max(1, math.ceil(round(n ** (1.0 / 3.0), 9)))
    k = np.arange(n)
    return SPACING * np.stack([k % side, (k // side) % side, k // (side * side)], axis=1).astype(float)


def build_model(n):
    """MJCF for n free boxes, gravity and contacts off."""
    hx, hy, hz = HALF_EXTENTS
    ix, iy, iz = INERTIA
    pos = grid_positions(n)
    bodies = "\n".join(
        f'<body name="v{i}" pos="{p[0]:.1f} {p[1]:.1f} {p[2]:.1f}"><freejoint/>'
        f'<geom type="box" size="{hx} {hy} {hz}" contype="0" conaffinity="0"/>'
        f'<inertial pos="0 0 0" mass="{MASS}" diaginertia="{ix} {iy} {iz}"/></body>'
        for i, p in enumerate(pos)
    )
    # MuJoCo's default arena is sized for contacts and is too large to allocate at n = 10^4;
    # without contacts or constraints a free body needs ~360 bytes of it.
    memory_mb = 4 + n // 1000
    xml = f"""<mujoco model="fleet-{n}">
  <option timestep="{DT}" gravity="0 0 0">
    <flag contact="disable" gravity="disable" constraint="disable" spring="disable" damper="disable"
          actuation="disable" sensor="disable" eulerdamp="disable"/>
  </option>
  <size memory="{memory_mb}M"/>
  <worldbody>
{bodies}
  </worldbody>
</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


class Fleet:
    """The model, its data, and the NumPy controller/hydrodynamics state."""

    def __init__(self, n):
        self.n = n
        self.model = build_model(n)
        assert self.model.nbody == n + 1 and self.model.nq == 7 * n and self.model.nv == 6 * n
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        # Views onto MuJoCo's arrays (no copies): qpos (pos, quat w x y z), qvel (linear velocity
        # in the world frame, angular velocity in the body frame, for a free joint).
        self.qpos = self.data.qpos.reshape(n, 7)
        self.qvel = self.data.qvel.reshape(n, 6)
        self.xfrc = self.data.xfrc_applied[1:]  # (n, 6), world force then world torque
        # The held velocity command (ring neighbours of i: i - 1 and i + 1 mod n).
        self.command = np.zeros((3, n))  # world frame, (3, n)
        # Target attitude: level at the initial heading (yaw of the initial quaternion).
        q = self.qpos[:, 3:7]
        yaw = np.arctan2(2.0 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1.0 - 2.0 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        self.tgt_c = np.cos(0.5 * yaw)  # q_target = (cos(yaw/2), 0, 0, sin(yaw/2))
        self.tgt_s = np.sin(0.5 * yaw)
        # Work buffers, (rows, n).
        self.rot = np.empty((3, 3, n))
        self.nu = np.empty((6, n))
        self.nu_ff = np.empty((6, n))
        self.g6 = np.zeros((6, n))
        self.acc = np.empty((6, n))

    def control_tick(self):
        """Consensus on the ring, clipped to SPEED_LIMIT in norm, held as the command."""
        x = self.qpos[:, 0:3].T.copy()  # (3, n)
        u = -(W_P / W_C) * (2.0 * x - np.roll(x, -1, axis=1) - np.roll(x, 1, axis=1))
        norm = np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        scale = np.minimum(1.0, SPEED_LIMIT / np.maximum(norm, 1e-300))
        np.multiply(u, scale, out=self.command)

    def wrench(self):
        """Autopilot + hydrodynamics for every vehicle, written to xfrc_applied.

        Structure-of-arrays layout ((3, n) and (6, n) arrays, constants as (6, 1) columns) so
        every NumPy loop runs along the vehicles; MuJoCo's (n, 7) / (n, 6) rows are transposed
        on the way in and out.
        """
        w, x, y, z = self.qpos[:, 3:7].T.copy()  # quaternion (w, x, y, z), body -> world
        vel = self.qvel.T.copy()  # (6, n): world linear velocity, body angular velocity
        # r[i, j] = R_ij, body -> world (world_i = sum_j R_ij body_j).
        r = self.rot
        xx, yy, zz = x * x, y * y, z * z
        xy, xz, yz = x * y, x * z, y * z
        wx, wy, wz = w * x, w * y, w * z
        r[0, 0] = 1.0 - 2.0 * (yy + zz)
        r[0, 1] = 2.0 * (xy - wz)
        r[0, 2] = 2.0 * (xz + wy)
        r[1, 0] = 2.0 * (xy + wz)
        r[1, 1] = 1.0 - 2.0 * (xx + zz)
        r[1, 2] = 2.0 * (yz - wx)
        r[2, 0] = 2.0 * (xz - wy)
        r[2, 1] = 2.0 * (yz + wx)
        r[2, 2] = 1.0 - 2.0 * (xx + yy)

        # Body-frame twist nu = (v_b, w_b), v_b = R^T v_world (row j of R is r[j]), and the
        # feed-forward twist (v_cmd_body, w_b), at which shoal takes the drag (no current).
        v = vel[0:3]
        c = self.command
        nu = self.nu
        nu[0:3] = r[0] * v[0] + r[1] * v[1] + r[2] * v[2]
        nu[3:6] = vel[3:6]
        nu_ff = self.nu_ff
        nu_ff[0:3] = r[0] * c[0] + r[1] * c[1] + r[2] * c[2]
        nu_ff[3:6] = vel[3:6]

        # Restoring g(eta) as a force on the vehicle: world down (0, 0, -1) in the body frame is
        # -(third row of R); weight along it at the CG, buoyancy against it at the CB:
        # r_B x f_B with r_B = (0, 0, ZB), f_B = -BUOYANCY down is (-ZB f_By, ZB f_Bx, 0).
        g6 = self.g6
        g6[0:3] = (BUOYANCY - WEIGHT) * r[2]
        g6[3] = -ZB * BUOYANCY * r[2, 1]
        g6[4] = ZB * BUOYANCY * r[2, 0]
        # g6[5] stays 0.

        # Attitude error: 2 * vector part of q^-1 (x) q_target, q_target = (ct, 0, 0, st), with
        # the sign that makes the scalar part (w ct + z st) non-negative.
        ct, st = self.tgt_c, self.tgt_s
        two = np.copysign(2.0, w * ct + z * st)
        acc = self.acc
        # Autopilot: desired body accelerations, then the desired body wrench.
        acc[0:3] = VEL_P * (nu_ff[0:3] - nu[0:3])
        acc[3] = ATT_P * two * (-ct * x - st * y) - ATT_D * nu[3]
        acc[4] = ATT_P * two * (st * x - ct * y) - ATT_D * nu[4]
        acc[5] = ATT_P * two * (st * w - ct * z) - ATT_D * nu[5]
        tau = M_EFF_C * acc + (D_LIN_C + D_QUAD_C * np.abs(nu_ff)) * nu_ff - g6

        # Fossen (diagonal M, no Coriolis, explicit damping): nu_dot = F / (M_RB + M_A); MuJoCo
        # is given M_RB nu_dot = SCALE * F.
        f = SCALE_C * (tau + g6 - (D_LIN_C + D_QUAD_C * np.abs(nu)) * nu)

        # Body -> world (column j of R is r[:, j]), into xfrc_applied (force, torque at CoM).
        fl, fa = f[0:3], f[3:6]
        self.xfrc[:, 0:3] = (r[:, 0] * fl[0] + r[:, 1] * fl[1] + r[:, 2] * fl[2]).T
        self.xfrc[:, 3:6] = (r[:, 0] * fa[0] + r[:, 1] * fa[1] + r[:, 2] * fa[2]).T

    def run(self, steps, start):
        """`steps` physics steps from global step index `start`; returns the next index."""
        m, d, step = self.model, self.data, mujoco.mj_step
        for k in range(start, start + steps):
            if k % STEPS_PER_TICK == 0:
                self.control_tick()
            self.wrench()
            step(m, d)
        return start + steps

    def run_split(self, steps, start):
        """As run(), timing the NumPy part and mj_step separately; returns (next, t_np, t_mj)."""
        m, d, step, clock = self.model, self.data, mujoco.mj_step, time.perf_counter
        t_np = t_mj = 0.0
        for k in range(start, start + steps):
            t0 = clock()
            if k % STEPS_PER_TICK == 0:
                self.control_tick()
            self.wrench()
            t1 = clock()
            step(m, d)
            t2 = clock()
            t_np += t1 - t0
            t_mj += t2 - t1
        return start + steps, t_np, t_mj


def bench(n, steps):
    fleet = Fleet(n)
    warm = max(10, steps // 10)
    k = fleet.run(warm, 0)
    t0 = time.perf_counter()
    k = fleet.run(steps, k)
    elapsed = time.perf_counter() - t0
    k, t_np, t_mj = fleet.run_split(steps, k)
    assert np.all(np.isfinite(fleet.data.qpos)) and np.all(np.isfinite(fleet.data.qvel))
    assert all(w.number == 0 for w in fleet.data.warning), "MuJoCo raised warnings"
    us = 1e6 * elapsed / steps
    parts = t_np + t_mj
    return {
        "n": n,
        "steps": steps,
        "us_per_step": round(us, 3),
        "vehicle_steps_per_s": round(n * steps / elapsed, 1),
        "mj_step_fraction": round(t_mj / parts, 4),
        "numpy_fraction": round(t_np / parts, 4),
        "mj_step_us_per_step": round(1e6 * t_mj / steps, 3),
        "numpy_us_per_step": round(1e6 * t_np / steps, 3),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE"),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, help="one fleet size (default: 5, 100, 1000 and 10000)")
    ap.add_argument("--steps", type=int, help="timed physics steps (default by N: 2000 / 400 / 100)")
    args = ap.parse_args(argv)
    ns = (args.n,) if args.n is not None else DEFAULT_NS
    for n in ns:
        if n < 3:
            ap.error("--n must be at least 3 (a ring)")
        steps = args.steps if args.steps is not None else default_steps(n)
        if steps < 1:
            ap.error("--steps must be positive")
        print(json.dumps(bench(n, steps)), flush=True)


if __name__ == "__main__":
    sys.exit(main())
