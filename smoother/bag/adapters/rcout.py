"""mavros_msgs/RCOut: PWM outputs (microseconds) of an ArduSub/PX4 autopilot.

``u = (pwm - pwm_neutral_us) / pwm_per_unit_input * input_scale`` for the
configured ``channels`` (one per thruster). A PWM of 0 means the output is
disabled (disarmed): the thruster is stopped, ``u = 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import FloatArray, Int64Array, option_number
from smoother.bag.adapters.thrusters import ArrayThrusterAdapter, input_scale
from smoother.bag.findings import Check, Decision
from smoother.errors import ConfigError
from smoother.streams import ThrusterInputs

DEFAULT_PWM_NEUTRAL_US = 1500.0


class RcOutAdapter(ArrayThrusterAdapter):
    """mavros_msgs/RCOut -> :class:`ThrusterInputs` through the PWM-to-input map."""

    msgtypes = ("mavros_msgs/msg/RCOut",)

    def array_of(self, msg: Any) -> Sequence[float]:
        """``channels`` (PWM, microseconds)."""
        channels: Sequence[float] = msg.channels
        return channels

    def convert(self, t_ns: Int64Array, values: FloatArray) -> ThrusterInputs:
        """Inputs from PWM; disabled outputs (PWM 0) become 0."""
        if self.channels is None or "pwm_per_unit_input" not in self.spec.options:
            raise ConfigError(
                f"[topics.thrusters] topic {self.spec.topic} is mavros_msgs/msg/RCOut: give "
                "channels = [...] and pwm_per_unit_input (microseconds per input unit)"
            )
        neutral = option_number(self.spec, "pwm_neutral_us", DEFAULT_PWM_NEUTRAL_US)
        per_unit = option_number(self.spec, "pwm_per_unit_input")
        t, pwm = self.select(t_ns, values)
        disabled = pwm == 0.0
        if np.any(disabled):
            rows = np.any(disabled, axis=1)
            self.findings.add(
                Check.THRUSTER_RANGE,
                Decision.REPAIR,
                f"topic {self.spec.topic}: {int(rows.sum())} messages have PWM 0 (output "
                "disabled) on a thruster channel: read as input 0 (thruster stopped)",
                role=self.role.value,
                topic=self.spec.topic,
                count=int(rows.sum()),
                t_ns=int(t[rows][0]),
            )
        u = np.where(disabled, 0.0, (pwm - neutral) / per_unit) * input_scale(self.spec)
        return ThrusterInputs(t_ns=t, u=u)
