"""The corpus of damaged bags and hostile inputs (tests/fuzz/corpus.py): each case ends as
it must, 0 with finite results and its repairs reported or 1 with one line naming the
problem, and never with a traceback (docs/robustness.md has the table)."""

from __future__ import annotations

import pytest

from tests.fuzz.corpus import CASES, Case
from tests.fuzz.kit import SECONDS_FLOOR, Status, run_cli, verdict


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_corpus_case(tmp_path, case: Case):
    prepared = case.build(tmp_path)
    run = run_cli(prepared.args, bound_s=SECONDS_FLOOR)
    outcome = verdict(run, output=prepared.output)
    assert outcome.status is case.expect, outcome.detail or run.stderr
    shown = outcome.detail if outcome.status is Status.ERROR else run.stdout + run.stderr
    assert case.contains in shown.replace(str(tmp_path), "..."), shown
