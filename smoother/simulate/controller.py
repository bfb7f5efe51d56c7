"""The vehicle's own closed loop: guidance from the leg plan, PID loops, thrust allocation.

Like the Falcon's cascade (paper section III): an outer loop gives reference
surge speed, heading and depth (here from the scenario's legs, with
line-of-sight guidance between waypoints), an inner loop of PID controllers
on the vehicle's navigation data computes the wanted forces
``[X, Y, Z, N]`` (surge, sway, heave, yaw; sway holds zero), and the
thrust allocation turns them into thruster inputs:

    F = pinv(T_sel) [X, Y, Z, N]^T,   u_i = F_i^-1(F_i)  clipped to the saturation

with ``T_sel`` the surge/sway/heave/yaw rows of the allocation matrix
(eqs. 21-23) and ``F_i^-1`` the inverse of the thruster's force curve (eq. 20);
a fully actuated vehicle also gets roll and pitch moments ``K, M`` that hold
it level.
Gains come from the navigation model's mass and damping by pole placement,
so the same controller flies any configured vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle
from smoother.errors import ScenarioError
from smoother.rotations import wrap_angle
from smoother.simulate.scenarios import Goto, Hold, Leg, Thrust
from smoother.thrusters import ThrusterBank

FloatArray = NDArray[np.float64]

#: A ``Goto`` leg ends when less than this along-track distance (m) is left.
ARRIVAL_RADIUS_M = 1.0
#: Line-of-sight lookahead distance (m).
LOOKAHEAD_M = 4.0

_SPEED_BANDWIDTH = 0.8  # rad/s, surge and sway speed loops
_HEADING_BANDWIDTH = 0.8  # rad/s, heading loop (triple pole)
_DEPTH_BANDWIDTH = 0.5  # rad/s, depth loop (triple pole)
_MAX_ACCELERATION = 0.05  # m/s^2, reference speed ramp
_MAX_TURN_RATE = 0.2  # rad/s, reference heading rate
_MAX_DEPTH_RATE = 0.2  # m/s, reference depth rate
_INTEGRAL_SHARE = 0.3  # an integrator may ask at most this share of a DOF's thrust
_ATTITUDE_BANDWIDTH = 1.5  # rad/s, roll and pitch hold of fully actuated vehicles
_INVERSE_GRID = 4001  # samples of each force curve for its inverse
_SURGE_SWAY_HEAVE_YAW = (0, 1, 2, 5)  # rows of [X, Y, Z, K, M, N]
_ROLL_PITCH = (3, 4)


@dataclass(frozen=True)
class Reference:
    """What the guidance asks for: surge speed (m/s), heading (rad, NED), depth (m).

    ``thrust``: the pilot's surge and sway force as fractions of their reach (a
    :class:`~smoother.simulate.scenarios.Thrust` leg); the speed loops then stand aside.
    """

    speed: float
    heading: float
    depth: float
    thrust: tuple[float, float] | None = None


@dataclass(frozen=True)
class NavigationState:
    """What the controller reads from the vehicle's navigation at a command instant.

    ``heading``, ``roll``, ``pitch`` (rad, ZYX Euler), ``depth`` (m, NED z),
    ``u, v`` surge/sway over ground (m/s), ``p, q, r`` body rates (rad/s),
    ``w_n`` vertical speed (m/s, NED, down positive), ``p_n`` position (m, NED).
    """

    p_n: FloatArray
    heading: float
    roll: float
    pitch: float
    depth: float
    u: float
    v: float
    p: float
    q: float
    r: float
    w_n: float


class Guidance:
    """Steps through a leg plan and gives the reference for the vehicle's current state.

    Consecutive :class:`Goto` legs follow the lines between their waypoints;
    a :class:`Goto` after another kind of leg starts its line at the vehicle's
    position. After the last leg the vehicle stops and holds its heading.
    """

    def __init__(self, legs: Sequence[Leg], start_heading: float, start_depth: float) -> None:
        self._legs = tuple(legs)
        self._index = -1
        self._leg_start_s = 0.0
        self._origin = np.zeros(2)
        self._heading_hold = start_heading
        self._last_depth = start_depth
        self._started = False

    @property
    def leg_index(self) -> int:
        """Index of the leg being flown (``len(legs)`` once the plan is done)."""
        return self._index

    def reference(self, t_s: float, nav: NavigationState) -> Reference:
        """Reference at time ``t_s`` (s from mission start) for navigation state ``nav``."""
        if not self._started:
            self._started = True
            self._advance(t_s, nav, previous_target=None)
        while self._index < len(self._legs):
            leg = self._legs[self._index]
            if isinstance(leg, Goto):
                reference = self._line_of_sight(leg, nav)
                if reference is not None:
                    return reference
                self._advance(t_s, nav, previous_target=np.array([leg.north, leg.east]))
                continue
            if t_s - self._leg_start_s < leg.duration_s:
                if isinstance(leg, Hold):
                    return Reference(0.0, self._heading_hold, leg.depth)
                heading = (
                    self._heading_hold if leg.heading_deg is None else math.radians(leg.heading_deg)
                )
                if isinstance(leg, Thrust):
                    return Reference(0.0, heading, leg.depth, thrust=(leg.surge, leg.sway))
                return Reference(leg.speed, heading, leg.depth)
            self._advance(t_s, nav, previous_target=None)
        return Reference(0.0, self._heading_hold, self._last_depth)

    def _advance(
        self, t_s: float, nav: NavigationState, previous_target: FloatArray | None
    ) -> None:
        self._index += 1
        self._leg_start_s = t_s
        self._heading_hold = nav.heading
        self._origin = nav.p_n[:2].copy() if previous_target is None else previous_target
        if self._index < len(self._legs):
            self._last_depth = self._legs[self._index].depth

    def _line_of_sight(self, leg: Goto, nav: NavigationState) -> Reference | None:
        """LOS heading to the line ``origin -> target``; None once the leg is done."""
        target = np.array([leg.north, leg.east])
        path = target - self._origin
        length = float(np.hypot(path[0], path[1]))
        if length < ARRIVAL_RADIUS_M:
            return None
        along_unit = path / length
        relative = nav.p_n[:2] - self._origin
        along = float(relative @ along_unit)
        if length - along < ARRIVAL_RADIUS_M:
            return None
        cross = float(along_unit[0] * relative[1] - along_unit[1] * relative[0])
        heading = math.atan2(along_unit[1], along_unit[0]) - math.atan2(cross, LOOKAHEAD_M)
        return Reference(leg.speed, heading, leg.depth)


class ThrusterInverse:
    """Inputs giving wanted thruster forces: the inverse of each force curve (eq. 20).

    Each curve is sampled from zero input out to either end of its clipped
    input range and kept up to its peak force on each side (a curve that
    falls again before saturation, like the T200 polynomial near full input,
    is never commanded past its peak); the increasing part is inverted by
    linear interpolation, and wanted forces beyond it give the peak's input.
    """

    def __init__(self, bank: ThrusterBank) -> None:
        lower = bank.clipped_inputs(np.full(bank.n, -np.inf))
        upper = bank.clipped_inputs(np.full(bank.n, np.inf))
        half = np.linspace(0.0, 1.0, _INVERSE_GRID)[:, None]
        negative = bank.static_forces(lower * half)  # from 0 down to the lower limit
        positive = bank.static_forces(upper * half)
        self._inputs: list[FloatArray] = []
        self._forces: list[FloatArray] = []
        for i, name in enumerate(bank.names):
            low_end = int(np.argmin(negative[:, i]))
            high_end = int(np.argmax(positive[:, i]))
            inputs = np.concatenate(
                [(lower[i] * half[low_end:0:-1, 0]), upper[i] * half[: high_end + 1, 0]]
            )
            forces = np.concatenate([negative[low_end:0:-1, i], positive[: high_end + 1, i]])
            if low_end == 0 or high_end == 0 or np.any(np.diff(forces) <= 0.0):
                raise ScenarioError(
                    f"thruster {name!r}: its force curve does not increase through zero input, "
                    "so the simulator's controller cannot invert it; check force_coefficients"
                )
            self._inputs.append(inputs)
            self._forces.append(forces)
        self.max_forces: FloatArray = np.array([min(-f[0], f[-1]) for f in self._forces])

    def inputs(self, forces: FloatArray) -> FloatArray:
        """Inputs (input units, saturated) for wanted forces (N), (n,)."""
        return np.array(
            [np.interp(f, self._forces[i], self._inputs[i]) for i, f in enumerate(forces.tolist())]
        )


class Controller:
    """PID loops on surge speed, sway speed (held at zero), heading and depth.

    Pole placement on the decoupled models ``m_j nu_j_dot + d_j nu_j = F_j`` of
    the navigation vehicle (``m_j`` = rigid-body plus added mass, ``d_j`` linear
    damping): speed loops are PI with a double pole at ``-w``
    (``Kp = 2 w - d/m``, ``Ki = w^2``), heading and depth PID with a triple pole
    (``Kp = 3 w^2``, ``Kd = 3 w - d/m``, ``Ki = w^3``), plus drag and
    net-buoyancy feedforward. References are shaped first: speed ramps at
    0.05 m/s^2, heading turns at most 0.2 rad/s, depth changes at most 0.2 m/s.
    Integrators are clamped so they never ask more than 30 % of a DOF's thrust.
    On a :class:`~smoother.simulate.scenarios.Thrust` leg the surge and sway forces are the
    pilot's (fractions of the most the thrusters give in that axis); heading and depth stay
    closed loop, and the speed loops restart from the speed reached.
    A vehicle whose thrusters reach all six DOF (the BlueROV2 Heavy, unlike the
    under-actuated Falcon) also holds roll and pitch at zero (PID, triple pole
    at 1.5 rad/s).
    """

    def __init__(self, vehicle: Vehicle, rate_hz: float) -> None:
        self.bank = ThrusterBank(vehicle.thrusters)
        self.inverse = ThrusterInverse(self.bank)
        self.dt = 1.0 / rate_hz
        added = np.diag(np.asarray(vehicle.added_mass, dtype=float))
        inertia = np.diag(np.asarray(vehicle.inertia_cg, dtype=float))
        mass = np.concatenate([vehicle.mass + added[:3], inertia + added[3:]])
        linear = np.asarray(vehicle.linear_damping, dtype=float)
        self._holds_attitude = bool(np.linalg.matrix_rank(self.bank.allocation_b) == 6)
        rows = _SURGE_SWAY_HEAVE_YAW + (_ROLL_PITCH if self._holds_attitude else ())
        selected = self.bank.allocation_b[list(rows), :]
        if np.linalg.matrix_rank(selected[:4]) < 4:
            raise ScenarioError(
                f"vehicle {vehicle.name!r}: its thrusters cannot produce surge, sway, heave and "
                "yaw independently, so the simulator's controller cannot fly it"
            )
        self._allocation_inverse = np.linalg.pinv(selected)
        dofs = list(_SURGE_SWAY_HEAVE_YAW)
        self._mass = mass[dofs]
        self._linear = linear[dofs]
        self._quadratic = np.asarray(vehicle.quadratic_damping, dtype=float)[dofs]
        ws, wh, wz = _SPEED_BANDWIDTH, _HEADING_BANDWIDTH, _DEPTH_BANDWIDTH
        d_over_m = self._linear / self._mass
        self._kp = np.array(
            [
                max(2 * ws - d_over_m[0], 0.5 * ws),
                max(2 * ws - d_over_m[1], 0.5 * ws),
                3 * wz**2,
                3 * wh**2,
            ]
        )
        self._kd = np.array(
            [0.0, 0.0, max(3 * wz - d_over_m[2], 0.0), max(3 * wh - d_over_m[3], 0.0)]
        )
        self._ki = np.array([ws**2, ws**2, wz**3, wh**3])
        wa = _ATTITUDE_BANDWIDTH
        self._attitude_mass = mass[list(_ROLL_PITCH)]
        self._attitude_kp = 3 * wa**2
        self._attitude_kd = np.maximum(
            3 * wa - linear[list(_ROLL_PITCH)] / self._attitude_mass, 0.0
        )
        self._attitude_ki = wa**3
        self._attitude_integral = np.zeros(2)
        attitude_reach = (
            np.abs(self.bank.allocation_b[list(_ROLL_PITCH), :]) @ self.inverse.max_forces
        )
        self._attitude_limit = (
            _INTEGRAL_SHARE * attitude_reach / (self._attitude_mass * self._attitude_ki)
        )
        self._net_buoyancy = vehicle.buoyancy - vehicle.weight
        reach = np.abs(selected[:4]) @ self.inverse.max_forces
        self._reach = reach
        self._integral_limit = _INTEGRAL_SHARE * reach / (self._mass * self._ki)
        self._integral = np.zeros(4)
        self._speed_ref: float | None = None
        self._heading_ref: float | None = None
        self._depth_ref: float | None = None

    def command(self, reference: Reference, nav: NavigationState) -> FloatArray:
        """Thruster inputs (n,), saturated, for one control period."""
        dt = self.dt
        if self._speed_ref is None or self._heading_ref is None or self._depth_ref is None:
            self._speed_ref, self._heading_ref, self._depth_ref = 0.0, nav.heading, nav.depth
        if reference.thrust is not None:  # the pilot drives: speed loops follow (bumpless)
            self._speed_ref = nav.u
            self._integral[:2] = 0.0
        speed_step = _clamp(reference.speed - self._speed_ref, _MAX_ACCELERATION * dt)
        self._speed_ref += speed_step
        turn = _clamp(float(wrap_angle(reference.heading - self._heading_ref)), _MAX_TURN_RATE * dt)
        self._heading_ref = float(wrap_angle(self._heading_ref + turn))
        dive = _clamp(reference.depth - self._depth_ref, _MAX_DEPTH_RATE * dt)
        self._depth_ref += dive

        errors = np.array(
            [
                self._speed_ref - nav.u,
                -nav.v,
                self._depth_ref - nav.depth,
                float(wrap_angle(self._heading_ref - nav.heading)),
            ]
        )
        rate_errors = np.array([0.0, 0.0, dive / dt - nav.w_n, turn / dt - nav.r])
        velocity_ref = np.array([self._speed_ref, 0.0, dive / dt, turn / dt])
        m = self._mass
        feedforward = self._linear * velocity_ref + self._quadratic * np.abs(velocity_ref) * (
            velocity_ref
        )
        feedforward[0] += m[0] * speed_step / dt
        feedforward[2] += self._net_buoyancy  # cancels M nu_dot = ... + (W - B) z_b
        self._integral = np.clip(
            self._integral + errors * dt, -self._integral_limit, self._integral_limit
        )
        wrench = feedforward + m * (
            self._kp * errors + self._kd * rate_errors + self._ki * self._integral
        )
        if self._holds_attitude:
            attitude = np.array([nav.roll, nav.pitch])
            self._attitude_integral = np.clip(
                self._attitude_integral + attitude * dt, -self._attitude_limit, self._attitude_limit
            )
            moments = -self._attitude_mass * (
                self._attitude_kp * attitude
                + self._attitude_kd * np.array([nav.p, nav.q])
                + self._attitude_ki * self._attitude_integral
            )
            wrench = np.concatenate([wrench, moments])
        if reference.thrust is not None:
            wrench[:2] = np.asarray(reference.thrust) * self._reach[:2]
        forces = self._allocation_inverse @ wrench
        return self.inverse.inputs(forces)


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
