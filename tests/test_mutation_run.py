"""The mutation report's arithmetic (tests/mutation_run.py): the Wilson interval and the estimate from a sample."""

from __future__ import annotations

import json
from pathlib import Path

import mutation_run
import pytest


def test_the_wilson_interval_matches_its_published_values() -> None:
    # Wilson score interval at 95 %: 8 of 10 gives 0.490–0.943 and 0 of 20 gives 0–0.161 (Newcombe 1998, table I)
    assert mutation_run._wilson(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert mutation_run._wilson(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)


def test_the_estimate_counts_the_judged_rest_and_applies_the_samples_rate_to_the_mutants_not_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """100 mutants: 40 judged before (30 killed, 10 survived, 2 of them equivalent), 60 not run, of which a sample
    of 10 was judged (8 killed, 1 survived and since killed by a test written for it, 1 equivalent). The rest not
    run: 50 + the sample's 10 = 60, of which 60·9/10 = 54 live; estimate from the run's own verdicts
    (30 + 54·8/9) / (30 + 8 + 54) = 78/92 = 84.8 % (the 8 unexplained counted)."""
    monkeypatch.setattr(mutation_run, "WORK", tmp_path)
    (tmp_path / "m").mkdir()
    names = [f"m.x_f__mutmut_{i}" for i in range(100)]
    codes: dict[str, int | None] = {n: None for n in names}
    for n in names[:30]:
        codes[n] = 1  # killed
    for n in names[30:40]:
        codes[n] = 0  # survived
    sample = names[40:50]
    for n in sample[:8]:
        codes[n] = 1
    codes[sample[8]] = codes[sample[9]] = 0
    notes = {names[30]: {"equivalent": "why"}, names[31]: {"equivalent": "why"}, sample[9]: {"equivalent": "why"},
             sample[8]: {"killed_by": "a test written for it"}}
    (tmp_path / "m" / "sample.json").write_text(json.dumps({"seed": 1, "from": 60, "names": sample}))
    text = mutation_run._estimate("m", codes, notes)
    low, high = mutation_run._wilson(8, 9)
    assert "estimated 84.8 %" in text
    assert f"(95 %: {100 * (30 + low * 54) / 92:.1f}–{100 * (30 + high * 54) / 92:.1f} %)" in text
    assert ("a random sample of 9 judged of the 60 not run (8 killed by the run, 1 not, 1 equivalent; 91.3 % counting"
            " the 1 killed since by tests written for them)") in text  # (30 + 54) / 92: the sample's rate is the run's
    (tmp_path / "m" / "sample.json").unlink()
    assert mutation_run._estimate("m", codes, notes) == ""
