"""Byte-mutation fuzzing of the three bag formats (seeded: every run sees the same mutants):
``inspect`` on 100 mutants, the kinematic EKF on 30 and the smoother on 8 per format. Each
run ends with 0 and finite results, or 1 and one line on stderr, within a time bound
proportional to the bag's size; never a traceback. ``scripts/fuzz_bags.py`` runs thousands
by hand."""

from __future__ import annotations

import shutil

import pytest

from tests.fuzz.kit import Status, bound_for, data_file, mutations, run_cli, verdict, write_mutant
from tests.fuzz.missions import FORMATS, FuzzMission, command_args, mutant_path, simulated_missions

INSPECT_MUTANTS = 100
EKF_MUTANTS = 30
SMOOTHER_MUTANTS = 8
SEED = 2024


@pytest.fixture(scope="module")
def missions(tmp_path_factory) -> dict[str, FuzzMission]:
    folder = tmp_path_factory.mktemp("fuzz-missions")
    return {m.fmt: m for m in simulated_missions(folder, duration_s=10.0)}


def _fuzz(mission: FuzzMission, command: str, count: int, folder) -> list[str]:
    failures = []
    size = data_file(mission.bag).stat().st_size
    for index, mutation in enumerate(mutations(size, count, SEED + len(command))):
        bag = write_mutant(mission.bag, mutation, mutant_path(folder, mission, index))
        args, output = command_args(mission, bag, command, folder / f"out{index}")
        outcome = verdict(run_cli(args, bound_s=bound_for(bag)), output=output)
        if outcome.status is Status.FAILURE:
            failures.append(f"{mutation.label()}: {outcome.detail}")
        if bag.is_dir():
            shutil.rmtree(bag)
        else:
            bag.unlink()
    return failures


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_inspect_survives_byte_mutants(missions, tmp_path, fmt):
    assert _fuzz(missions[fmt], "inspect", INSPECT_MUTANTS, tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_ekf_reconstruct_survives_byte_mutants(missions, tmp_path, fmt):
    assert _fuzz(missions[fmt], "ekf-kinematic", EKF_MUTANTS, tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_smoother_reconstruct_survives_byte_mutants(missions, tmp_path, fmt):
    assert _fuzz(missions[fmt], "isam2", SMOOTHER_MUTANTS, tmp_path) == []
