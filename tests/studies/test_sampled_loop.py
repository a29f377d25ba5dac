"""The sampled-loop study: the floors of the UR5 cycle under sampling, noise and friction."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.studies.sampled_loop import LAWS, condition_scenario

pytestmark = pytest.mark.slow  # long runs of the studies


@pytest.fixture(scope="module")
def sampled_b() -> pa.Result:
    return condition_scenario("slotine_li_bank", "b").run()


def test_slotine_li_bank_learns_under_sampling(sampled_b: pa.Result) -> None:
    for mode, values in sampled_b.visits().rms_by_mode().items():
        # measured: fifth/first 0.225 (empty) and 0.195 (carrying); at most 0.3 (1.3× margin), so a learner
        # half as good (0.45, 0.39) fails
        assert values[4] <= 0.3 * values[0], (mode, values)


@pytest.mark.parametrize("law", LAWS)
def test_every_law_stays_bounded_with_noise_friction_and_sigma(law: str) -> None:
    result = condition_scenario(law, "c", duration=40.0).run()
    assert result.t[-1] == pytest.approx(40.0)
    # measured max|e| [rad]: mode_bank 0.424, computed_torque 0.318, slotine_li_bank 0.0101, slotine_li 0.0203;
    # bounds 1.4–1.5× those, so twice the error fails for every law
    limit = {"mode_bank": 0.6, "computed_torque": 0.45, "slotine_li_bank": 0.015, "slotine_li": 0.03}[law]
    assert np.abs(result.error).max() < limit, law



def test_the_report_runs_every_law_under_every_condition_in_workers(tmp_path: Path) -> None:
    """The study itself, shortened, on two workers: a row per law and condition, all bounded (condition (d) used
    to be refused by the pre-run check in a worker, which reached the caller as joblib's BrokenProcessPool)."""
    from piecewise_adaptive.studies.sampled_loop import CONDITIONS, realtime_report  # noqa: PLC0415

    text = realtime_report(tmp_path / "realtime.md", duration=1.0, workers=2).read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and line.endswith(" | yes |")]
    assert len(rows) == len(LAWS) * len(CONDITIONS)
    assert "Runs that did not stay bounded: none." in text
