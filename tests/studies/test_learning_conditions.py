"""Condition (c) against (b) for the Slotine–Li bank (slow; its own file, so that the test workers share it out): the
issue's floors, on the UR5 cycle's first 48 s (three visits of each mode)."""

from __future__ import annotations

import pytest

from piecewise_adaptive.studies import learning


@pytest.mark.slow
def test_slotine_li_bank_under_noise_and_friction_tracks_within_three_times_its_clean_loop() -> None:
    """Gradient learning, friction in the model (80 s, make learning): (c)/(b) from the 3rd visit at most 1.41×,
    validation after the 3rd visit 1.68/1.52 % (empty/carrying). Before Γ = γ·K_D,jj for the friction columns, (c)
    tracked at 0.86–0.91 mrad on the 3rd visit, 4.9–5.6× (b)'s 0.16–0.18: this test failed."""
    c = learning.run_one("c_model", "slotine_li_bank", "gradient", duration=48.0)
    b = learning.run_one("b", "slotine_li_bank", "gradient", duration=48.0)
    assert c.stopped is None
    assert b.stopped is None
    for mode, rms in c.rms.items():
        assert len(rms) == 3
        assert rms[2] <= 3.0 * b.rms[mode][2], (mode, rms, b.rms[mode])  # measured 0.81× and 1.09× (empty, carrying)
        assert c.validation[mode][2] <= 0.02, (mode, c.validation[mode])
    # where the error sits: the light wrist's friction (start 0.4 for 0.5) learnt, measured −0.026 N·m·s/rad and
    # +0.035 N·m off at 48 s (−0.008 and +0.017 with the Coulomb column at sign q̇, not sign q̇_r: near a reversal
    # the law's column and the plant's friction now differ; the old Γ ∝ D_jj² left it at −0.1: it hardly moved);
    # bounds at about 2×, half the start's error
    assert len(c.viscous_error) == 6
    assert abs(c.viscous_error[5]) <= 0.05
    assert abs(c.coulomb_error[5]) <= 0.07
