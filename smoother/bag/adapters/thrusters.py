"""What the thruster-input adapters share: channel selection and the thruster count.

A message carries an array of values (Float64MultiArray ``data``, RCOut
``channels``); ``channels = [...]`` in ``[topics.thrusters]`` picks one index
per thruster (in the vehicle's thruster order), otherwise the array must hold
exactly one value per thruster. ``input_scale`` multiplies the result (e.g.
100 to turn inputs in [-1, 1] into percent).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import (
    Adapter,
    Conversion,
    FloatArray,
    Int64Array,
    option_number,
)
from smoother.bag.findings import Check, Decision, Findings
from smoother.config.model import TopicSpec
from smoother.errors import ConfigError
from smoother.roles import Role
from smoother.streams import ThrusterInputs

#: Array values kept per message when the vehicle's thruster count is unknown.
MAX_ARRAY_VALUES = 32


def configured_channels(spec: TopicSpec) -> list[int] | None:
    """The ``channels`` option, if given."""
    channels = spec.options.get("channels")
    if channels is None:
        return None
    if not isinstance(channels, list | tuple) or not all(isinstance(c, int) for c in channels):
        raise ConfigError(
            f"[topics.thrusters] channels must be a list of indices, got {channels!r}"
        )
    return [int(c) for c in channels]


def input_scale(spec: TopicSpec) -> float:
    """The ``input_scale`` option (default 1)."""
    return option_number(spec, "input_scale", 1.0)


class ArrayThrusterAdapter(Adapter):
    """Base of the adapters whose messages carry one array of thruster (or fin) values."""

    role = Role.THRUSTERS

    def __init__(self, spec: TopicSpec, conversion: Conversion, findings: Findings) -> None:
        super().__init__(spec, conversion, findings)
        self.channels = configured_channels(spec)
        # Column 0 holds the array length; then the first values of the array.
        self.extra_width = 1 + max(
            MAX_ARRAY_VALUES, self.expected_count() or 0, max(self.channels or [-1]) + 1
        )

    def expected_count(self) -> int | None:
        """How many values the vehicle needs (None: unknown): one per thruster."""
        return self.conversion.thruster_count

    def array_of(self, msg: Any) -> Sequence[float]:
        """The message's array of values."""
        raise NotImplementedError

    def extra(self, msg: Any) -> Sequence[float]:
        """Array length, then the values, NaN-padded to a fixed width."""
        array = self.array_of(msg)
        width = self.extra_width - 1
        values = [float(x) for x in array[:width]]
        return [float(len(array)), *values, *([float("nan")] * (width - len(values)))]

    def select(self, t_ns: Int64Array, values: FloatArray) -> tuple[Int64Array, FloatArray]:
        """Stamps and (N, thrusters) raw values of the usable messages (see module doc)."""
        lengths = values[:, 0].astype(np.int64)
        array = values[:, 1:]
        topic, role = self.spec.topic, self.role.value
        count = self.expected_count()
        noun = "fin" if self.role is Role.FINS else "thruster"
        if self.channels is not None:
            if count is not None and len(self.channels) != count:
                self.findings.add(
                    Check.THRUSTER_COUNT,
                    Decision.FAIL,
                    f"[topics.{role}] channels lists {len(self.channels)} {noun}s but the "
                    f"vehicle has {count}: give one channel index per {noun}",
                    role=role,
                    topic=topic,
                )
            usable = lengths > max(self.channels)
            columns = self.channels
            expected = f"more than {max(self.channels)} values (channels = {self.channels})"
        else:
            n = count if count is not None else _most_common(lengths)
            usable = lengths == n
            columns = list(range(n))
            expected = f"{n} values, one per {noun}"
        bad = int((~usable).sum())
        if bad and bad == len(usable):
            seen = ", ".join(str(k) for k in sorted(set(lengths.tolist())))
            self.findings.add(
                Check.THRUSTER_COUNT,
                Decision.FAIL,
                f"topic {topic}: messages carry {seen} values but the mission needs {expected}: "
                f"set channels = [...] in [topics.{role}] (one index per {noun}) or fix the "
                f"vehicle's {noun}s",
                role=role,
                topic=topic,
                count=bad,
            )
        elif bad:
            self.findings.add(
                Check.THRUSTER_COUNT,
                Decision.DROP,
                f"topic {topic}: {bad} messages do not carry {expected}: dropped",
                role=role,
                topic=topic,
                count=bad,
                t_ns=int(t_ns[~usable][0]),
            )
        return t_ns[usable], array[usable][:, columns]


def _most_common(lengths: Int64Array) -> int:
    if lengths.size == 0:
        return 0
    return int(Counter(lengths.tolist()).most_common(1)[0][0])


class Float64MultiArrayAdapter(ArrayThrusterAdapter):
    """std_msgs/Float64MultiArray (header-less: log time) -> :class:`ThrusterInputs`."""

    msgtypes = ("std_msgs/msg/Float64MultiArray",)

    def array_of(self, msg: Any) -> Sequence[float]:
        """``data``."""
        data: Sequence[float] = msg.data
        return data

    def convert(self, t_ns: Int64Array, values: FloatArray) -> ThrusterInputs:
        """Inputs: the selected values times ``input_scale``."""
        t, u = self.select(t_ns, values)
        return ThrusterInputs(t_ns=t, u=u * input_scale(self.spec))
