"""Six-degree-of-freedom truth: RK4 integration of the truth vehicle in closed loop.

State ``x = [p_n (3), q_nb_wxyz (4), nu (6)]`` with ``nu = [v_b; omega_b]``
the velocity over ground in body FRD, plus one force state per thruster
(first-order lag). The hydrodynamics act on the relative velocity
``nu_r = nu - [R_bn c_n; 0]`` (:class:`smoother.vehicle.HydrodynamicModel`,
eq. 5b), and the ground velocity follows as

    nu_dot = nu_r_dot + [R_bn c_dot_n - omega_b x (R_bn c_n); 0]

(the rate of the current seen in the rotating body frame: the second term is
the rotation of the body under a constant current, the first the current's
own slow change, applied kinematically). Further

    p_n_dot = R_nb v_b,   q_dot = 1/2 S(omega_b) q   (eqs. 4, 28)
    a_b = v_b_dot + omega_b x v_b                    (inertial acceleration, eq. 27b)

Thruster inputs are held between commands, so over one step the lagged
forces follow the exact solution ``f(s) = F(u) + (f - F(u)) exp(-s / T)``
and RK4 uses them at the stage times. ``q`` is normalised after every step.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smoother import quaternions
from smoother.config.model import Vehicle
from smoother.config.units import Quantity, unit_factor
from smoother.errors import ScenarioError
from smoother.fins import FinBank
from smoother.rotations import skew
from smoother.simulate.controller import Guidance, NavigationState, Reference
from smoother.simulate.scenarios import Current
from smoother.simulate.timing import Timing
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class Truth:
    """The true trajectory, columnar, one row per stamp (NED world, FRD body, SI).

    ``p_n`` body-origin position (m); ``q_nb_wxyz`` attitude (body to NED);
    ``v_n`` and ``v_b`` velocity over ground (m/s) in NED and body axes;
    ``omega_b`` angular rate (rad/s); ``a_b`` inertial acceleration of the body
    origin in body axes (m/s^2); ``omega_dot_b`` angular acceleration (rad/s^2);
    ``c_n`` water current (m/s, NED); ``thruster_forces`` the (lagged) thruster
    forces acting (N) and ``inputs`` the held inputs (input units), one column per
    configured thruster, then one per fin of a fin-steered vehicle.
    """

    t_ns: Int64Array
    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    v_b: FloatArray
    omega_b: FloatArray
    a_b: FloatArray
    omega_dot_b: FloatArray
    c_n: FloatArray
    thruster_forces: FloatArray
    inputs: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def rows(self, selection: slice | NDArray[np.bool_] | Int64Array) -> Truth:
        """The truth at a subset of its rows (a slice, a mask or indices)."""
        return Truth(**{f.name: getattr(self, f.name)[selection] for f in fields(self)})

    def at(self, t_ns: ArrayLike) -> Truth:
        """The truth at arbitrary stamps inside its span.

        Vectors are interpolated linearly between the two neighbouring rows,
        the attitude by slerp; ``inputs`` are held (the row at or before the
        stamp). ScenarioError for a stamp outside ``[t_ns[0], t_ns[-1]]``.
        """
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if len(self) < 2:
            raise ScenarioError("truth needs at least two rows to interpolate")
        if t.size and (t.min() < self.t_ns[0] or t.max() > self.t_ns[-1]):
            raise ScenarioError(
                f"stamps outside the simulated span [{int(self.t_ns[0])}, {int(self.t_ns[-1])}] ns"
            )
        held = np.searchsorted(self.t_ns, t, side="right") - 1
        left = np.minimum(held, len(self) - 2)
        span = (self.t_ns[left + 1] - self.t_ns[left]).astype(float)
        frac = ((t - self.t_ns[left]).astype(float) / span)[:, None]

        def lerp(values: FloatArray) -> FloatArray:
            result: FloatArray = values[left] + frac * (values[left + 1] - values[left])
            return result

        return Truth(
            t_ns=t,
            p_n=lerp(self.p_n),
            q_nb_wxyz=quaternions.slerp(self.q_nb_wxyz[left], self.q_nb_wxyz[left + 1], frac[:, 0]),
            v_n=lerp(self.v_n),
            v_b=lerp(self.v_b),
            omega_b=lerp(self.omega_b),
            a_b=lerp(self.a_b),
            omega_dot_b=lerp(self.omega_dot_b),
            c_n=lerp(self.c_n),
            thruster_forces=lerp(self.thruster_forces),
            inputs=self.inputs[held],
        )

    @staticmethod
    def concatenate(chunks: Sequence[Truth]) -> Truth:
        """Join consecutive chunks that share their boundary row (the duplicate is dropped)."""
        if not chunks:
            raise ScenarioError("no truth chunks to join")
        parts = [chunks[0], *(c.rows(slice(1, None)) for c in chunks[1:])]
        return Truth(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Truth)}
        )


class Controls(Protocol):
    """An autopilot: the inputs (thrusters, then fins) for a reference and a state."""

    def command(self, reference: Reference, nav: NavigationState) -> FloatArray:
        """The inputs for one control period."""
        ...


class FinInputs:
    """The fins' deflections (rad, clipped) of the fin part of a command (input units)."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.bank = FinBank(vehicle.fins)
        self.n = self.bank.n
        self._factors = np.array(
            [unit_factor(Quantity.ANGLE, f.input_unit) or 1.0 for f in vehicle.fins]
        )

    def angles(self, inputs: FloatArray) -> FloatArray | None:
        """Deflections (rad), or None for a vehicle without fins."""
        return self.bank.clipped(inputs * self._factors) if self.n else None


class TruthDynamics:
    """The right-hand side of the truth ODE, lean enough for a long RK4 loop.

    It evaluates exactly :meth:`HydrodynamicModel.nu_dot` of
    ``HydrodynamicModel.thrust_tau(forces, nu_r)`` (a test checks this), with
    the model's matrices folded once into

        nu_r_dot = K [F_eff; z_b; nu_r; |nu_r| nu_r (1 + k_s |v_r|)] - (T nu_r) nu_r

    where ``K = M^-1 [T_b, G, -D_l, -diag(d_q)]``, ``T`` the
    Coriolis tensor of eq. 11 premultiplied by ``M^-1`` and
    ``F_eff = F max(0, 1 - k_t max(0, d_i . v_r))``.
    """

    def __init__(self, model: HydrodynamicModel) -> None:
        vehicle, mismatch = model.vehicle, model.mismatch
        M_inv = model.M_inv
        M_sym = 0.5 * (model.M + model.M.T)
        weight, buoyancy = vehicle.weight, vehicle.buoyancy
        G = np.vstack(
            [
                (weight - buoyancy) * np.eye(3),
                weight * skew(np.asarray(vehicle.r_b_cg, dtype=float))
                - buoyancy * skew(np.asarray(vehicle.r_b_cb, dtype=float)),
            ]
        )
        linear = np.diag(np.asarray(vehicle.linear_damping, dtype=float)) + np.asarray(
            mismatch.linear_damping_coupling, dtype=float
        )
        allocation = model.thrusters.allocation_b
        self.n_thrusters = allocation.shape[1]
        quadratic = np.diag(np.asarray(vehicle.quadratic_damping, dtype=float))
        self._K = np.hstack([M_inv @ allocation, M_inv @ G, -M_inv @ linear, -M_inv @ quadratic])
        coriolis = np.zeros((6, 6, 6))  # C(nu) nu = sum_jk coriolis[:, j, k] nu_j nu_k
        for j in range(6):
            a_b = M_sym[:, j]
            for k in range(6):
                e_k = np.eye(6)[k]
                coriolis[:3, j, k] = np.cross(e_k[3:], a_b[:3])
                coriolis[3:, j, k] = np.cross(e_k[:3], a_b[:3]) + np.cross(e_k[3:], a_b[3:])
        self._T = np.einsum("il,ljk->ijk", M_inv, coriolis).reshape(36, 6)
        self._directions: list[list[float]] = allocation[:3, :].T.tolist()
        self._speed_gain = float(mismatch.quadratic_damping_speed_gain)
        self._thrust_loss = float(mismatch.thrust_loss_per_speed)
        self._fins = FinBank(vehicle.fins) if vehicle.fins else None
        self._M_inv = M_inv

    def derivative(
        self,
        x: Sequence[float],
        forces: Sequence[float],
        c_n: Sequence[float],
        c_dot_n: Sequence[float],
        fin_angles: FloatArray | None = None,
    ) -> list[float]:
        """``x_dot`` (13) for state ``x``, thruster forces (N), current and its rate (NED),
        and the fins' deflections (rad) of a fin-steered vehicle (:mod:`smoother.fins`).

        Plain floats in and out: the RK4 loop calls this four times a step.
        """
        _, _, _, q0, q1, q2, q3, u, v, w, p, q, r = x
        r00 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
        r01 = 2.0 * (q1 * q2 - q0 * q3)
        r02 = 2.0 * (q1 * q3 + q0 * q2)
        r10 = 2.0 * (q1 * q2 + q0 * q3)
        r11 = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
        r12 = 2.0 * (q2 * q3 - q0 * q1)
        r20 = 2.0 * (q1 * q3 - q0 * q2)
        r21 = 2.0 * (q2 * q3 + q0 * q1)
        r22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
        cn, ce, cd = c_n
        # the current in body axes, R_bn c_n, and the relative velocity
        cu = r00 * cn + r10 * ce + r20 * cd
        cv = r01 * cn + r11 * ce + r21 * cd
        cw = r02 * cn + r12 * ce + r22 * cd
        ur, vr, wr = u - cu, v - cv, w - cw
        f = list(forces)
        if self._thrust_loss > 0.0:  # F max(0, 1 - k_t max(0, d . v_r)), without max() calls
            k_t = self._thrust_loss
            for i, (dx, dy, dz) in enumerate(self._directions):
                inflow = dx * ur + dy * vr + dz * wr
                if inflow > 0.0:
                    gain = 1.0 - k_t * inflow
                    f[i] = f[i] * gain if gain > 0.0 else 0.0
        s = 1.0 + self._speed_gain * math.sqrt(ur * ur + vr * vr + wr * wr)
        y = np.array(
            [
                *f,
                r20,
                r21,
                r22,
                ur,
                vr,
                wr,
                p,
                q,
                r,
                abs(ur) * ur * s,
                abs(vr) * vr * s,
                abs(wr) * wr * s,
                abs(p) * p * s,
                abs(q) * q * s,
                abs(r) * r * s,
            ]
        )
        nu_r = y[self.n_thrusters + 3 : self.n_thrusters + 9]
        accelerations = self._K @ y - (self._T @ nu_r).reshape(6, 6) @ nu_r
        if self._fins is not None and fin_angles is not None:
            accelerations += self._M_inv @ self._fins.tau(nu_r, fin_angles)
        a0, a1, a2, a3, a4, a5 = accelerations.tolist()
        dn, de, dd = c_dot_n
        # rate of R_bn c_n: R_bn c_dot_n - omega x (R_bn c_n)
        rate_u = r00 * dn + r10 * de + r20 * dd - (q * cw - r * cv)
        rate_v = r01 * dn + r11 * de + r21 * dd - (r * cu - p * cw)
        rate_w = r02 * dn + r12 * de + r22 * dd - (p * cv - q * cu)
        return [
            r00 * u + r01 * v + r02 * w,
            r10 * u + r11 * v + r12 * w,
            r20 * u + r21 * v + r22 * w,
            0.5 * (-p * q1 - q * q2 - r * q3),
            0.5 * (p * q0 + r * q2 - q * q3),
            0.5 * (q * q0 - r * q1 + p * q3),
            0.5 * (r * q0 + q * q1 - p * q2),
            a0 + rate_u,
            a1 + rate_v,
            a2 + rate_w,
            a3,
            a4,
            a5,
        ]


@dataclass(frozen=True)
class InitialState:
    """Where the truth starts: position (m, NED), attitude, ground velocity, thruster forces."""

    p_n: FloatArray
    q_nb_wxyz: FloatArray
    nu: FloatArray
    thruster_forces: FloatArray


def _navigation_state(x: Sequence[float]) -> NavigationState:
    """What the vehicle's INS reports to its controller (the truth: a perfect INS)."""
    n, e, z, q0, q1, q2, q3, u, v, w, p, q, r = x
    r20 = 2.0 * (q1 * q3 - q0 * q2)
    r21 = 2.0 * (q2 * q3 + q0 * q1)
    r22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    return NavigationState(
        p_n=np.array([n, e, z]),
        heading=math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3)),
        roll=math.atan2(r21, r22),
        pitch=-math.asin(max(-1.0, min(1.0, r20))),
        depth=z,
        u=u,
        v=v,
        p=p,
        q=q,
        r=r,
        w_n=r20 * u + r21 * v + r22 * w,
    )


def integrate_truth(
    model: HydrodynamicModel,
    controller: Controls,
    guidance: Guidance,
    *,
    current: Current,
    timing: Timing,
    initial: InitialState,
    chunk_steps: int,
) -> Iterator[Truth]:
    """Integrate the closed loop over the whole grid, yielding consecutive truth chunks.

    Each chunk holds grid rows ``k0..k1`` inclusive; the next chunk starts with
    row ``k1`` again (see :meth:`Truth.concatenate`). Inputs change only at
    command steps and hold until the next one. The loop works on plain floats:
    numpy calls on 13-vectors cost more than the arithmetic.
    """
    dynamics = TruthDynamics(model)
    bank = model.thrusters
    dt = timing.step_s
    half = 0.5 * dt
    sixth = dt / 6.0
    lagged = (bank.time_constants > 0.0).tolist()
    safe = np.where(bank.time_constants > 0.0, bank.time_constants, 1.0)
    decay_half = np.where(lagged, np.exp(-half / safe), 0.0).tolist()
    decay_full = np.where(lagged, np.exp(-dt / safe), 0.0).tolist()

    q_start = np.asarray(initial.q_nb_wxyz, dtype=float)
    x: list[float] = np.concatenate(
        [initial.p_n, q_start / np.linalg.norm(q_start), initial.nu]
    ).tolist()
    force_state: list[float] = np.asarray(initial.thruster_forces, dtype=float).tolist()
    fins = FinInputs(model.vehicle)
    inputs = np.zeros(bank.n + fins.n)
    target: list[float] = bank.static_forces(inputs[: bank.n]).tolist()
    angles = fins.angles(inputs[bank.n :])
    forces_now = force_state
    x_dot = [0.0] * 13

    def start_row(k: int, c: Sequence[float], c_dot: Sequence[float]) -> None:
        """Command (at command steps) and the state derivative at the start of step ``k``."""
        nonlocal inputs, target, angles, forces_now, x_dot
        if k % timing.command_every == 0:
            nav = _navigation_state(x)
            inputs = controller.command(guidance.reference(k * dt, nav), nav)
            target = bank.static_forces(inputs[: bank.n]).tolist()
            angles = fins.angles(inputs[bank.n :])
        forces_now = [
            f if lag else t for f, t, lag in zip(force_state, target, lagged, strict=True)
        ]
        x_dot = dynamics.derivative(x, forces_now, c, c_dot, angles)

    for k0 in range(0, timing.n_steps, chunk_steps):
        k1 = min(k0 + chunk_steps, timing.n_steps)
        stage_s = (2 * k0 + np.arange(2 * (k1 - k0) + 1)) * half
        c_stage: list[list[float]] = current.c_n(stage_s).tolist()
        c_dot_stage: list[list[float]] = current.c_dot_n(stage_s).tolist()
        if k0 == 0:
            start_row(0, c_stage[0], c_dot_stage[0])
        states = [x]
        derivatives = [x_dot]
        forces_rows = [forces_now]
        input_rows = [inputs]
        for i in range(k1 - k0):
            c_half, c_end = c_stage[2 * i + 1], c_stage[2 * i + 2]
            cd_half, cd_end = c_dot_stage[2 * i + 1], c_dot_stage[2 * i + 2]
            f_half = [
                t + (f - t) * d for f, t, d in zip(forces_now, target, decay_half, strict=True)
            ]
            f_end = [
                t + (f - t) * d for f, t, d in zip(forces_now, target, decay_full, strict=True)
            ]
            k_1 = x_dot
            k_2 = dynamics.derivative(
                [a + half * b for a, b in zip(x, k_1, strict=True)], f_half, c_half, cd_half, angles
            )
            k_3 = dynamics.derivative(
                [a + half * b for a, b in zip(x, k_2, strict=True)], f_half, c_half, cd_half, angles
            )
            k_4 = dynamics.derivative(
                [a + dt * b for a, b in zip(x, k_3, strict=True)], f_end, c_end, cd_end, angles
            )
            x = [
                a + sixth * (b1 + 2.0 * (b2 + b3) + b4)
                for a, b1, b2, b3, b4 in zip(x, k_1, k_2, k_3, k_4, strict=True)
            ]
            norm = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
            x[3:7] = [x[3] / norm, x[4] / norm, x[5] / norm, x[6] / norm]
            force_state = f_end
            start_row(k0 + i + 1, c_end, cd_end)
            states.append(x)
            derivatives.append(x_dot)
            forces_rows.append(forces_now)
            input_rows.append(inputs)
        yield _chunk(
            timing.stamps(k0, k1),
            states=np.array(states),
            derivatives=np.array(derivatives),
            forces=np.array(forces_rows),
            inputs=np.array(input_rows),
            c_n=np.array(c_stage[::2]),
        )


def _chunk(
    t_ns: Int64Array,
    *,
    states: FloatArray,
    derivatives: FloatArray,
    forces: FloatArray,
    inputs: FloatArray,
    c_n: FloatArray,
) -> Truth:
    q = states[:, 3:7]
    v_b = states[:, 7:10]
    omega_b = states[:, 10:13]
    return Truth(
        t_ns=t_ns,
        p_n=states[:, :3],
        q_nb_wxyz=q,
        v_n=derivatives[:, :3],
        v_b=v_b,
        omega_b=omega_b,
        a_b=derivatives[:, 7:10] + np.cross(omega_b, v_b),
        omega_dot_b=derivatives[:, 10:13],
        c_n=c_n,
        thruster_forces=forces,
        inputs=inputs,
    )
