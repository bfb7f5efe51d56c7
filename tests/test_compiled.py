"""Compiled kernels: they still work where numba cannot cache them."""

from __future__ import annotations

import logging
from typing import Any

import numba
import pytest

import smoother.compiled as compiled_module
from smoother.compiled import compiled


def test_a_refused_cache_compiles_per_process(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    real_njit = numba.njit

    def njit_without_cache_locations(*args: Any, **kwargs: Any) -> Any:
        if kwargs.get("cache"):
            raise RuntimeError("cannot cache function 'add': no locator available for file 'x.py'")
        return real_njit(*args, **kwargs)

    monkeypatch.setattr(numba, "njit", njit_without_cache_locations)
    monkeypatch.setattr(compiled_module, "_uncached_modules", set())

    def add(a: float, b: float) -> float:
        return a + b

    def twice(a: float) -> float:
        return 2.0 * a

    with caplog.at_level(logging.WARNING, logger="smoother.compiled"):
        assert compiled(add)(1.0, 2.0) == 3.0
        assert compiled(twice)(2.0) == 4.0
    warnings = [r for r in caplog.records if "NUMBA_CACHE_DIR" in r.getMessage()]
    assert len(warnings) == 1  # once per module
    assert "no locator available" in warnings[0].getMessage()
