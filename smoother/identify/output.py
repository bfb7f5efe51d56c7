"""The files of ``hydronav calibrate model``: the identified configuration and its report.

The configuration is the input one with the identified values in place
(:func:`smoother.config.loader.config_to_toml_dict`, so ``reconstruct`` reads it as is),
every identified value with its 1-sigma in a comment above its key, the missions and the
date on top, and one warning line per pair of parameters these data do not separate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from smoother.config.loader import config_to_toml_dict
from smoother.errors import OutputError
from smoother.identify.fit import ParameterEstimate, Status
from smoother.identify.parameters import AXES, COORDINATES
from smoother.identify.run import Identification
from smoother.identify.toml_text import commented_toml
from smoother.output import write_text_atomic

#: Which TOML key holds each parameter group, and in which table.
_KEYS: dict[str, tuple[str, str]] = {
    "added_mass": ("vehicle", "added_mass"),
    "linear_damping": ("vehicle", "linear_damping"),
    "quadratic_damping": ("vehicle", "quadratic_damping"),
    "r_b_cb": ("vehicle", "r_b_cb"),
    "time_constant": ("vehicle.thrusters", "time_constant"),
}

FORCE_REFERENCE = (
    "Force reference: the configured thruster force curves. Eq. 5 is homogeneous in "
    "inertia, damping and thrust (scaling all three changes no motion), so no recording "
    "separates a thrust scale from the others: the inertia and damping below are those of "
    "a vehicle whose thrusters give the configured force."
)


def identified_toml(identification: Identification, *, config_name: str) -> str:
    """The identified configuration's TOML text (module docstring)."""
    fit = identification.fit
    header = [
        f"Vehicle model identified by `hydronav calibrate model` on {identification.created_utc}",
        f"from {config_name} and the missions:",
        *(f"  {m}" for m in identification.missions),
    ]
    if identification.held_out:
        header += ["held out (replay only):", *(f"  {m}" for m in identification.held_out)]
    header += [
        "Identified values carry their 1-sigma in the comment above their key; values the data",
        "do not excite, and everything else, are as in the input (fit report beside this file).",
        *_wrapped(FORCE_REFERENCE),
        *(line for w in fit.warnings for line in _wrapped(f"WARNING: {w}")),
        "",
    ]
    comments = {
        _KEYS[group]: _group_comment([e for e in fit.estimates if e.parameter.group == group])
        for group in _KEYS
    }
    return commented_toml(
        config_to_toml_dict(identification.identified), header=header, comments=comments
    )


def write_identified(path: Path, identification: Identification, *, config_name: str) -> None:
    """Write :func:`identified_toml` to ``path`` atomically."""
    try:
        write_text_atomic(path, identified_toml(identification, config_name=config_name))
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err.strerror}") from err


def _group_comment(estimates: Sequence[ParameterEstimate]) -> list[str]:
    identified = [e for e in estimates if e.status is not Status.NOT_EXCITED]
    held = [e for e in estimates if e.status is Status.NOT_EXCITED]
    lines = []
    if identified:
        lines.append("identified (1-sigma): " + ", ".join(_value(e) for e in identified))
    lines += [
        f"  {_label(e)}: not separable from {e.partner} on these data (see the warning on top)"
        for e in identified
        if e.status is Status.NOT_SEPARABLE
    ]
    if held:
        lines.append(
            "as configured (not excited by these data): " + ", ".join(_label(e) for e in held)
        )
    return [line for text in lines for line in _wrapped(text)]


def _label(estimate: ParameterEstimate) -> str:
    p = estimate.parameter
    if p.group == "time_constant":
        return "every thruster"
    return (COORDINATES if p.group == "r_b_cb" else AXES)[p.index]


def _value(estimate: ParameterEstimate) -> str:
    value = format_value(estimate.value, estimate.sigma)
    return f"{_label(estimate)} {value} {estimate.parameter.unit}"


def decimals(sigma: float) -> int | None:
    """Decimals that show two significant digits of ``sigma`` (None: not a sigma)."""
    if not (math.isfinite(sigma) and sigma > 0.0):
        return None
    return max(0, 1 - math.floor(math.log10(sigma)))


def format_value(value: float, sigma: float) -> str:
    """``value +- sigma`` to two significant digits of the sigma (``value`` alone without
    one); scientific below 1e-4."""
    places = decimals(sigma)
    if places is None:
        return f"{value:.5g}"
    if sigma < 1e-4:
        return f"{value:.2g} +- {sigma:.2g}"
    return f"{value:.{places}f} +- {sigma:.{places}f}"


def _wrapped(text: str, width: int = 96) -> list[str]:
    """``text`` in lines of at most ``width`` characters (continuations indented)."""
    lines: list[str] = []
    current = ""
    for word in text.split():
        if current and len(current) + 1 + len(word) > width:
            lines.append(current)
            current = "  " + word
        else:
            current = f"{current} {word}" if current else word
    if current:
        lines.append(current)
    return lines
