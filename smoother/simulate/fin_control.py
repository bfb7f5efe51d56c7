"""The autopilot of a fin-steered vehicle: propeller speed loop, rudders for heading, planes
for depth.

A torpedo AUV cannot push sideways or down: its propeller sets the speed and its fins
turn it. Loops (on the vehicle's navigation data, as the ROV controller's):

- speed: PI on the surge speed with drag feedforward; the surge force goes to the
  thrusters through their allocation and the inverse force curves;
- heading: PID on the heading (triple pole at 0.8 rad/s on the yaw inertia) gives the
  wanted yaw moment ``N``; the rudders (fins whose lift is sideways) share it,
  ``delta_r = N / (dN/d delta)`` at the current speed
  (:meth:`smoother.fins.FinBank.lift_per_rad`);
- depth: the depth error asks for a pitch, ``theta_ref = -atan(k (z_ref - z))`` with
  ``k = 0.15 / u`` (a 0.15 rad/s depth loop through ``z_dot = -u sin(theta)``), within
  +-15 deg, and a pitch PID (triple pole at 0.8 rad/s) the moment ``M`` the stern
  planes give.

Fin deflections are clipped to each fin's range and returned in its input unit, after
the thruster inputs: the command is ``[thruster inputs..., fin inputs...]``.
References are shaped as in :mod:`smoother.simulate.controller`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle
from smoother.config.units import Quantity, unit_factor
from smoother.errors import ScenarioError
from smoother.fins import FinBank
from smoother.rotations import wrap_angle
from smoother.simulate.controller import NavigationState, Reference, ThrusterInverse
from smoother.thrusters import ThrusterBank

FloatArray = NDArray[np.float64]

_SPEED_BANDWIDTH = 0.5  # rad/s
_HEADING_BANDWIDTH = 0.8  # rad/s, triple pole
_PITCH_BANDWIDTH = 0.8  # rad/s, triple pole
_DEPTH_RATE = 0.15  # rad/s, depth loop through the pitch
_MAX_PITCH = math.radians(15.0)
_MAX_ACCELERATION = 0.05  # m/s^2
_MAX_TURN_RATE = 0.1  # rad/s
_MAX_DEPTH_RATE = 0.2  # m/s
_MIN_CONTROL_SPEED = 0.5  # m/s: below it the fins are taken at this speed
_INTEGRAL_SHARE = 0.3


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class FinController:
    """Speed, heading and depth of a fin-steered vehicle (module docstring)."""

    def __init__(self, vehicle: Vehicle, rate_hz: float) -> None:
        self.bank = ThrusterBank(vehicle.thrusters)
        self.inverse = ThrusterInverse(self.bank)
        self.fins = FinBank(vehicle.fins)
        self.dt = 1.0 / rate_hz
        surge = self.bank.allocation_b[0]
        if not np.any(surge > 0.0):
            raise ScenarioError(
                f"vehicle {vehicle.name!r}: no thruster pushes forward, so the simulator's fin "
                "autopilot cannot fly it"
            )
        self._surge_allocation = surge / float(surge @ surge)
        lift = self.fins.lift_directions
        self._rudders = np.abs(lift[:, 1]) > 0.5
        self._planes = np.abs(lift[:, 2]) > 0.5
        if not (np.any(self._rudders) and np.any(self._planes)):
            raise ScenarioError(
                f"vehicle {vehicle.name!r}: the fin autopilot needs rudders (sideways lift) and "
                "stern planes (vertical lift)"
            )
        self._fin_per_rad = np.array(
            [1.0 / (unit_factor(Quantity.ANGLE, f.input_unit) or 1.0) for f in vehicle.fins]
        )
        added = np.diag(np.asarray(vehicle.added_mass, dtype=float))
        inertia = np.diag(np.asarray(vehicle.inertia_cg, dtype=float))
        self._mass_x = vehicle.mass + added[0]
        self._inertia_q = inertia[1] + added[4]
        self._inertia_r = inertia[2] + added[5]
        self._linear_x = float(vehicle.linear_damping[0])
        self._quadratic_x = float(vehicle.quadratic_damping[0])
        self._righting = vehicle.weight * float(vehicle.r_b_cg[2]) - vehicle.buoyancy * float(
            vehicle.r_b_cb[2]
        )
        self._integrals = np.zeros(3)  # speed, heading, pitch
        self._limits = np.array([0.5, 0.3, 0.2])  # of the integrals: m, rad s, rad s
        self._speed_ref: float | None = None
        self._heading_ref = 0.0
        self._depth_ref = 0.0

    def command(self, reference: Reference, nav: NavigationState) -> FloatArray:
        """Thruster inputs then fin inputs (input units), for one control period."""
        dt = self.dt
        if self._speed_ref is None:
            self._speed_ref, self._heading_ref, self._depth_ref = 0.0, nav.heading, nav.depth
        step = _clamp(reference.speed - self._speed_ref, _MAX_ACCELERATION * dt)
        self._speed_ref += step
        turn = _clamp(float(wrap_angle(reference.heading - self._heading_ref)), _MAX_TURN_RATE * dt)
        self._heading_ref = float(wrap_angle(self._heading_ref + turn))
        self._depth_ref += _clamp(reference.depth - self._depth_ref, _MAX_DEPTH_RATE * dt)

        ws, wh, wp = _SPEED_BANDWIDTH, _HEADING_BANDWIDTH, _PITCH_BANDWIDTH
        u_ref = self._speed_ref
        speed_error = u_ref - nav.u
        heading_error = float(wrap_angle(self._heading_ref - nav.heading))
        speed = max(abs(nav.u), _MIN_CONTROL_SPEED)
        depth_error = self._depth_ref - nav.depth
        pitch_ref = -math.atan(_DEPTH_RATE / speed * depth_error)
        pitch_ref = _clamp(pitch_ref, _MAX_PITCH)
        pitch_error = pitch_ref - nav.pitch
        self._integrals = np.clip(
            self._integrals + dt * np.array([speed_error, heading_error, pitch_error]),
            -self._limits,
            self._limits,
        )
        surge = (
            self._linear_x * u_ref
            + self._quadratic_x * abs(u_ref) * u_ref
            + self._mass_x * (step / dt + 2 * ws * speed_error + ws**2 * self._integrals[0])
        )
        yaw_moment = self._inertia_r * (
            3 * wh**2 * heading_error + 3 * wh * (turn / dt - nav.r) + wh**3 * self._integrals[1]
        )
        pitch_moment = self._inertia_q * (
            3 * wp**2 * pitch_error - 3 * wp * nav.q + wp**3 * self._integrals[2]
        ) + self._righting * math.sin(nav.pitch)
        effect = self.fins.lift_per_rad(speed)
        deflection = np.zeros(self.fins.n)
        deflection[self._rudders] = yaw_moment / float(np.sum(effect[5, self._rudders]))
        deflection[self._planes] = pitch_moment / float(np.sum(effect[4, self._planes]))
        fins = self.fins.clipped(deflection) * self._fin_per_rad
        thrusters = self.inverse.inputs(self._surge_allocation * surge)
        return np.concatenate([thrusters, fins])
