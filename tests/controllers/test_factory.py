"""ControllerBuilder: relative Γ, per-mode gains and bad adaptation settings refused."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.factory import ControllerBuilder
from piecewise_adaptive.studies.robustness import sweep_scenario


def test_relative_gamma_scales_with_the_initial_estimate() -> None:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    sc = sc.replace(controller=dataclasses.replace(sc.controller, gamma="relative", gamma_scale=2.0,
                                                   gamma_floor=0.1, consistency="none"))
    gam = sc.builder.gamma_matrix([sc.modes[0]])[0]
    theta = np.abs(sc.builder.initial_estimate(sc.modes[0]))
    masses = np.arange(0, 60, 10)
    floor = 0.1 * theta[masses].max()
    assert np.allclose(gam[masses], 2.0 * np.maximum(theta[masses], floor) ** 2)
    assert np.all(gam[sc.robot.layout.armature] == 0.0)  # frozen


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"consistency": "cholesky"}, pa.UnknownNameError, "'logdet', 'none'"),
        ({"sigma": -1.0}, pa.ConfigError, "sigma"),
        ({"gamma": [1.0, 2.0]}, pa.ConfigError, "gamma"),
        ({"gamma": "absolute"}, pa.UnknownNameError, "relative"),
        ({"bounds": {"wrist_3_link.mass": [0, 1]}}, pa.UnknownNameError, "wrist_3_link.m"),
        ({"bounds": {"wrist_3_link.m": [2, 1]}}, pa.ConfigError, "lower <= upper"),
        ({"freeze": ["wrist_3_link.m"]}, pa.ConfigError, "logdet"),
        ({"estimate_scale": -1.0}, pa.ConfigError, "physically consistent"),
    ],
)
def test_bad_adaptation_settings(changes: dict[str, object], error: type[Exception], match: str) -> None:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    with pytest.raises(error, match=match):
        sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]



@pytest.mark.parametrize("kind", ["computed_torque", "mode_bank", "slotine_li", "slotine_li_bank"])
def test_each_adaptive_kind_is_built_as_asked(kind: str) -> None:
    """The law has the kind asked for, uses the bank it is given, and a fresh single estimate starts from the
    schedule's first mode (here "carrying") and knows its arm."""
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(sc, schedule=pa.PeriodicSchedule(["carrying", "empty"], 8.0))
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind))  # type: ignore[arg-type]
    law = sc.build_controller()
    assert law.kind == kind
    bank = law.bank  # type: ignore[attr-defined]
    assert (bank.robot_name, bank.nv) == ("ur5", 6)
    carrying = sc.builder.initial_estimate(sc.modes[1])
    if kind in ("computed_torque", "slotine_li"):
        assert bank.n_slots == 1
        assert np.array_equal(bank.estimates[0], carrying)
    given = bank.copy()
    given.estimates *= 1.01
    assert sc.build_controller(given).bank is given  # type: ignore[attr-defined]


def test_kd_bandwidth_sets_every_modes_own_rate_from_the_model_it_starts_with() -> None:
    """K_D = k·D̂(q0) with D̂ the model the law starts the mode with: on an arm of our own whose 0.2 kg wrist
    carries 1.5 kg in one mode, D(q0)⁻¹K_D has every eigenvalue at 0.8·k in each mode for the bank (its
    slots start at 0.8 θ*_i), at k for the nominal law, and the single estimate uses the first mode's
    model everywhere (the 1.5 kg is unknown to it); a per-mode KD_bandwidth replaces k for its mode."""
    robot = pa.Robot.from_urdf_text(arm_urdf(4, masses=(3.0, 2.0, 1.0, 0.2)))
    modes = [pa.Mode("empty", robot), pa.Mode("carrying", robot.with_payload(1.5, [0.0, 0.0, 0.03]))]
    q0 = np.array([0.1, 0.6, -0.8, 0.4])
    true_d = [m.robot.mass_matrix(q0) for m in modes]

    def rates(kind: str, **changes: object) -> list[np.ndarray]:
        settings = pa.ControllerSettings(kind=kind, kd_bandwidth=6.0, **changes)  # type: ignore[arg-type]
        gains = ControllerBuilder(settings, robot, modes, q0=q0).passivity_gains()
        return [np.sort(np.linalg.eigvals(np.linalg.solve(d, g.kd)).real) for d, g in zip(true_d, gains, strict=True)]

    for r in rates("slotine_li_bank"):
        np.testing.assert_allclose(r, 0.8 * 6.0, rtol=1e-9)
    for r in rates("passivity_nominal"):
        np.testing.assert_allclose(r, 6.0, rtol=1e-9)
    empty, carrying = rates("slotine_li")
    np.testing.assert_allclose(empty, 0.8 * 6.0, rtol=1e-9)
    assert carrying.min() < 0.1 * 4.8  # the wrist with the unknown part: far slower (measured 0.14 1/s)
    per_mode = rates("slotine_li_bank", modes={"carrying": pa.ModeSettings(kd_bandwidth=20.0)})
    np.testing.assert_allclose(per_mode[0], 4.8, rtol=1e-9)
    np.testing.assert_allclose(per_mode[1], 0.8 * 20.0, rtol=1e-9)


def _friction_arm_of_our_own(base: Path, kind: str, **controller: object) -> pa.Scenario:
    """5 joints, light wrist (0.6 and 0.3 kg links), viscous 0.4 N·m·s/rad and Coulomb 0.3 N·m on every joint."""
    text = arm_urdf(5, masses=(4.0, 3.0, 1.5, 0.6, 0.3)).replace(
        "</joint>", '<dynamics damping="0.4" friction="0.3"/></joint>')
    (base / "own5.urdf").write_text(text)
    return pa.Scenario.from_dict({
        "robot": {"urdf": "own5.urdf", "friction": True},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 0.8, "com": [0, 0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 4.0},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, **controller},
        "simulation": {"duration": 16.0, "control": "sampled", "control_rate": 1000.0},
    }, base)


@pytest.mark.parametrize(("kind", "kd"), [("slotine_li_bank", None), ("slotine_li", 4.0), ("mode_bank", None)])
def test_positive_parameters_adapt_with_the_laws_own_joint_scale(kind: str, kd: float | None, tmp_path: Path) -> None:
    """Γ of an armature or friction parameter, written out for this arm (b = 0.4 N·m·s/rad, f = 0.3 N·m on every
    joint; a loop fast enough that no cap binds): Slotine–Li γ · (K_D,jj + b) with K_D,jj = max(10 D_jj, b,
    f / (Λ · 0.01 rad) = 3 N·m·s/rad) from the bandwidth, or the given KD (s ≈ (K_D + b)⁻¹Wθ̃); computed torque
    γ · D_jj² for the armatures and γ · 2 · 0.05 · (D_jj K0_j)² for the frictions, the stiffness D_jj K0_j =
    max(100 D_jj, f / 0.01 rad = 30 N·m/rad) (its regressor is D̂⁻¹W: rate 0.05 γ E[W²])."""
    sc = _friction_arm_of_our_own(tmp_path, kind, **({} if kd is None else {"KD": kd}))
    builder = ControllerBuilder(sc.controller, sc.robot, sc.modes, first_mode="empty", q0=sc.q0, control_rate=1e9)
    d = np.diag(builder.reference_inertia())
    kd_jj = {"slotine_li_bank": np.maximum(10.0 * d, 3.0), "slotine_li": np.full(5, 4.0)}
    lay = sc.robot.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    blocks = {lay.armature.start: d**2, lay.viscous.start: 0.1 * np.maximum(100.0 * d, 30.0) ** 2}
    gam = builder.gamma_matrix([sc.modes[0]])[0]
    for block in (lay.armature, lay.viscous, lay.coulomb):
        expected = kd_jj[kind] + 0.4 if kind in kd_jj else blocks.get(block.start, blocks[lay.viscous.start])
        np.testing.assert_allclose(gam[block], expected, rtol=1e-12)


@pytest.mark.slow
@pytest.mark.mutation
def test_slotine_li_learns_a_light_wrists_friction(tmp_path: Path) -> None:
    """With Γ ∝ D_jj² (the computed-torque scale) the wrist's friction hardly moved: after 16 s its estimates were
    still 19.9 % and 20.0 % off (they start 20 % low) and the 2nd-visit RMS was 48.9/35.7 mrad (empty/part). With
    Γ ∝ K_D,jj and K_D = 10 D̂ the last two joints' estimates ended 0.4–13.3 % off, the 2nd-visit RMS 25.2/18.2 mrad.
    With the friction floors (K_D,jj ≥ b, K_D Λ ≥ f / 0.01 rad; Γ ∝ K_D,jj + b): 0.2–10.7 % off, 2.27/3.07 mrad.
    Bounds: 18 % off (the D_jj² scale's 19.9 % fails it) and 1.3× today's RMS (K_D = 10 D̂'s is 11× and 5.9×)."""
    sc = _friction_arm_of_our_own(tmp_path, "slotine_li_bank")
    result = sc.run()
    lay = sc.robot.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    true, end = result.theta_true[0], result.theta_hat[-1, 0]
    for block in (lay.viscous, lay.coulomb):
        off = np.abs(end[block] - true[block]) / true[block]
        assert np.all(off[3:] <= 0.18), off  # measured 0.002 and 0.015 (viscous), 0.025 and 0.107 (Coulomb)
    rms = result.visits().rms_by_mode()
    assert rms["empty"][1] <= 1.3 * 0.00227, rms
    assert rms["part"][1] <= 1.3 * 0.00307, rms


#: the groups of relative Γ, by parameter name: each parameter's floor is gamma_floor × the largest |θ̂(0)| of its
#: kind over the bodies (masses, first moments, inertia entries, armatures, viscous, Coulomb coefficients)
KINDS = {"m": "mass", "mc_x": "first", "mc_y": "first", "mc_z": "first", "I_xx": "inertia", "I_xy": "inertia",
         "I_yy": "inertia", "I_xz": "inertia", "I_yz": "inertia", "I_zz": "inertia", "armature": "armature",
         "viscous": "viscous", "coulomb": "coulomb"}


def test_relative_gamma_floors_each_kind_of_parameter_by_its_own_largest(tmp_path: Path) -> None:
    """On an arm of our own with friction in its URDF and no armature: every entry of Γ is
    gamma_scale · max(|θ̂_k(0)|, gamma_floor · max over its kind)², computed here from the parameter names, and a kind
    that is zero everywhere (the armatures) gets the unit scale."""
    text = arm_urdf(3, masses=(4.0, 2.0, 0.1))  # the last link light: its mass and inertias are floored
    for j, (damping, friction) in enumerate([(0.8, 2.0), (0.3, 0.05), (0.01, 0.4)], start=1):
        text = text.replace(f'<joint name="joint{j}" type="revolute">',
                            f'<joint name="joint{j}" type="revolute"><dynamics damping="{damping}" '
                            f'friction="{friction}"/>', 1)
    (tmp_path / "arm.urdf").write_text(text)
    sc = pa.Scenario.from_dict({
        "robot": {"urdf": "arm.urdf", "friction": True},
        "modes": [{"name": "empty"}],
        "schedule": {"kind": "periodic", "sequence": ["empty"], "period": 1.0},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": "mode_bank", "gamma": "relative", "gamma_scale": 2.0, "gamma_floor": 0.1,
                       "consistency": "none"},
        "simulation": {"duration": 1.0},
    }, tmp_path)
    gam = sc.builder.gamma_matrix([sc.modes[0]])[0]
    theta = np.abs(sc.builder.initial_estimate(sc.modes[0]))
    kinds = np.array([KINDS[name.split(".")[1]] for name in sc.robot.parameter_names()])
    assert theta[kinds == "armature"].max() == 0.0
    assert theta[kinds == "viscous"].min() > 0.0  # the URDF's dynamics are read
    for kind in ("mass", "inertia", "viscous", "coulomb"):  # each kind has an entry its floor lifts
        assert theta[kinds == kind].min() < 0.1 * theta[kinds == kind].max()
    assert theta[sc.robot.parameter_names().index("link3.I_xx")] < 0.1 * theta[kinds == "inertia"].max()
    expected = np.empty_like(theta)
    for kind in set(kinds):
        group = kinds == kind
        top = theta[group].max()
        expected[group] = 2.0 * (np.maximum(theta[group], 0.1 * top) if top > 0.0 else 1.0) ** 2
    np.testing.assert_allclose(gam, expected, rtol=1e-15)
    assert len(set(kinds)) == 6


def test_build_controller_is_the_scenarios_law_and_starts_a_shared_estimate_from_the_first_mode() -> None:
    """pa.build_controller(settings, robot, modes) builds what a scenario builds; for a single shared estimate
    (``slotine_li``) ``first_mode`` names the mode whose initial estimate it starts from."""
    sc = pa.load_scenario("ur5_payload_cycle")
    q, v, _ = sc.reference.evaluate(0.3)
    state = pa.LoopState(6).set(0.3, q + 0.01, v, q, v, np.zeros(6))
    for kind in ("mode_bank", "slotine_li"):
        settings = dataclasses.replace(sc.controller, kind=kind)
        ours = sc.replace(controller=settings).build_controller()
        built = pa.build_controller(settings, sc.robot, sc.modes)
        assert type(built) is type(ours)
        np.testing.assert_array_equal(built.torque(state, built.begin_segment(0)),
                                      ours.torque(state, ours.begin_segment(0)))
    builder = ControllerBuilder(dataclasses.replace(sc.controller, kind="slotine_li"), sc.robot, sc.modes)
    for first in ("empty", "carrying"):
        law = pa.build_controller(dataclasses.replace(sc.controller, kind="slotine_li"), sc.robot, sc.modes,
                                  first_mode=first)
        start = builder.initial_estimate(sc.modes[sc.mode_names.index(first)])
        np.testing.assert_array_equal(law.bank.estimates[0], start)  # type: ignore[attr-defined]
    assert not np.array_equal(builder.initial_estimate(sc.modes[0]), builder.initial_estimate(sc.modes[1]))
    saved = sc.build_controller().bank.copy()  # type: ignore[attr-defined]
    saved.estimates[:] *= 1.01
    on_saved = pa.build_controller(sc.controller, sc.robot, sc.modes, saved)
    assert on_saved.bank is saved  # type: ignore[attr-defined]  # a saved bank is the law's, not a fresh one


def test_an_initial_estimate_outside_its_bounds_is_refused_before_the_run_with_advice_that_works() -> None:
    """Bounds hold for every mode: [0, 1] kg on the UR5's last link leaves out the carrying mode's initial estimate
    (its payload is lumped on that link: 2.55 kg). The law is refused when built, naming the parameter, the mode and
    the bounds; it was refused at the first step as "too coarse for this adaptation gain". The advice (widen the
    bounds to include it) builds a law that runs."""
    sc = pa.load_scenario("ur5_payload_cycle")
    settings = dataclasses.replace(sc.controller, bounds={"wrist_3_link.m": [0.0, 1.0]})
    with pytest.raises(pa.ConfigError, match=re.escape(
            "initial estimate of 'wrist_3_link.m' (mode 'carrying'): got 2.55032, expected a value within its bounds "
            "[0, 1]: widen bounds['wrist_3_link.m'] to include it, or start from another estimate")):
        sc.replace(controller=settings)  # a scenario builds its law when it is made: before any run
    wide = sc.replace(controller=dataclasses.replace(sc.controller, bounds={"wrist_3_link.m": [0.0, 3.0]}))
    assert wide.replace(duration=0.5).run().t[-1] == pytest.approx(0.5)
    for kind in ("computed_torque", "slotine_li"):  # a single estimate starts from the first mode's: inside
        single = sc.replace(controller=dataclasses.replace(settings, kind=kind))
        assert single.build_controller().kind == kind


def test_a_saved_bank_with_a_negative_armature_is_refused_under_the_logdet_metric() -> None:
    """With consistency = 'logdet' armatures and friction are bounded below by 0: a bank whose estimate breaks that
    (edited by hand, or learnt with consistency = 'none') is refused by name when the law is built on it."""
    sc = pa.load_scenario("ur5_payload_cycle")
    bank = sc.build_controller().bank.copy()  # type: ignore[attr-defined]
    bank.estimates[1, sc.robot.parameter_names().index("elbow_joint.armature")] = -0.01
    with pytest.raises(pa.ConfigError, match=re.escape(
            "initial estimate of 'elbow_joint.armature' (mode 'carrying'): got -0.01, expected a value within its "
            "bounds [0, inf] (armature and friction are >= 0 with consistency = 'logdet')")):
        sc.build_controller(bank)
    none = sc.replace(controller=dataclasses.replace(sc.controller, consistency="none"))
    assert none.build_controller(bank).bank is bank  # type: ignore[attr-defined]


def test_gains_set_from_the_inertia_use_a_configuration_the_arm_can_reach() -> None:
    """Without q0, K_D = bandwidth · D̂(q0) is set at q = 0 brought inside the joint limits: for a turntable carrying
    a slide whose range is [0.2, 0.5] m, D is singular at zero reach (the independent check got "KD: expected a
    positive-definite matrix", for a gain it never gave) and regular at 0.2 m."""
    limit = 'effort="50" velocity="1"'
    rod = '<inertia ixx="0.002" iyy="0.002" izz="0" ixy="0" ixz="0" iyz="0"/>'
    text = (f'<robot name="turn_and_reach"><link name="base"/>'
            f'<link name="arm"><inertial><mass value="0.5"/>{rod}</inertial></link>'
            f'<link name="slider"><inertial><mass value="1.0"/>{rod}</inertial></link>'
            f'<joint name="turn" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
            f'<limit lower="-3" upper="3" {limit}/></joint>'
            f'<joint name="reach" type="prismatic"><parent link="arm"/><child link="slider"/><axis xyz="1 0 0"/>'
            f'<limit lower="0.2" upper="0.5" {limit}/></joint></robot>')
    arm = pa.Robot.from_urdf_text(text, name="turn_and_reach")
    settings = pa.ControllerSettings(kind="slotine_li_bank", consistency="none")
    law = pa.make_controller(robot=arm, modes={"empty": arm}, settings=settings).law
    kd = law.gains[0].kd  # type: ignore[attr-defined]
    start = arm.with_parameters(settings.estimate_scale * arm.parameters())  # the law's initial model
    np.testing.assert_allclose(kd, settings.kd_bandwidth * start.mass_matrix(np.array([0.0, 0.2])), rtol=1e-12)
    assert np.linalg.eigvalsh(kd).min() > 0.0


def test_a_built_single_estimate_slotine_li_sets_every_modes_kd_from_its_own_estimate() -> None:
    """The law ``build`` makes for kind "slotine_li" (not the builder's gains alone): K_D = k·D̂(q0) with D̂ the
    single estimate the law starts with (0.8 of the first mode, "empty"), the same matrix in every mode, though
    the other mode carries 1.5 kg at the wrist (its true D(q0) differs by up to 0.96 kg·m², measured)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(4, masses=(3.0, 2.0, 1.0, 0.2)))
    modes = [pa.Mode("empty", robot), pa.Mode("carrying", robot.with_payload(1.5, [0.0, 0.0, 0.03]))]
    q0 = np.array([0.1, 0.6, -0.8, 0.4])
    settings = pa.ControllerSettings(kind="slotine_li", kd_bandwidth=6.0)
    law = ControllerBuilder(settings, robot, modes, q0=q0).build()
    assert isinstance(law, pa.SlotineLi)
    estimate = law.bank.estimates[0]
    np.testing.assert_allclose(estimate, 0.8 * robot.parameters(), rtol=1e-15)
    expected = 6.0 * robot.with_parameters(estimate).mass_matrix(q0)
    assert np.abs(modes[1].robot.mass_matrix(q0) - modes[0].robot.mass_matrix(q0)).max() > 0.5  # 0.96 measured
    for gains in law.gains:
        np.testing.assert_allclose(gains.kd, expected, rtol=1e-12, atol=0.0)  # measured: 0 off (the same products)


def test_the_positive_parameters_scale_is_kd_bandwidth_times_the_inertia_and_a_bad_one_is_named() -> None:
    """Slotine–Li without KD: Γ's factor of each armature parameter is KD_bandwidth · D_jj(q0) of the arm as loaded
    (written out with its mass matrix); a KD_bandwidth of 0 is refused naming the setting and its unit, even where
    each mode gives its own KD (so only this scale reads the global KD_bandwidth)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(1.0, [0.0, 0.0, 0.05]))]
    q0 = np.array([0.2, -0.5, 0.7])
    settings = pa.ControllerSettings(kind="slotine_li_bank", kd_bandwidth=6.0)
    factor = ControllerBuilder(settings, robot, modes, q0=q0).positive_gains()
    np.testing.assert_allclose(factor, 6.0 * np.diag(robot.mass_matrix(q0)), rtol=1e-14)
    own_kd = {m.name: pa.ModeSettings(kd=5.0) for m in modes}
    bad = pa.ControllerSettings(kind="slotine_li_bank", kd_bandwidth=0.0, modes=own_kd)
    assert len(ControllerBuilder(bad, robot, modes, q0=q0).passivity_gains()) == 2  # the modes' own KD: no error
    with pytest.raises(pa.ConfigError, match=r"^KD_bandwidth \[1/s\]: got 0"):
        ControllerBuilder(bad, robot, modes, q0=q0).positive_gains()


def test_a_bad_kd_bandwidth_of_a_mode_is_refused_naming_the_key_and_the_mode() -> None:
    """A mode's own KD_bandwidth of 0 (no K_D from it) is refused by the gains with the TOML key's own spelling,
    KD_bandwidth, its unit and the value, and a note naming the mode; the other mode's gains are not at fault."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2))
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(0.5, [0.0, 0.0, 0.05]))]
    settings = pa.ControllerSettings(kind="slotine_li_bank", kd_bandwidth=6.0,
                                     modes={"part": pa.ModeSettings(kd_bandwidth=0.0)})
    with pytest.raises(pa.ConfigError, match=r"^KD_bandwidth \[1/s\]: got 0\.0, expected a number > 0") as caught:
        ControllerBuilder(settings, robot, modes, q0=np.array([0.1, 0.3])).passivity_gains()
    assert caught.value.what == "KD_bandwidth [1/s]"
    assert caught.value.__notes__ == ["in the gains of mode 'part'"]


# ---------------------------------------------------------------- the default gains with the joints' friction in view
#: per joint (viscous b [N·m·s/rad], Coulomb f [N·m]): heavy damping at the shoulder, a light wrist with large
#: friction for its inertia, a wrist whose damping time D/b (0.14 ms) is shorter than a 1 ms loop's period
ROUGH = ((8.0, 1.0), (4.0, 0.8), (2.0, 0.5), (1.0, 0.3))


def _rough_urdf_arm(friction: bool = True) -> pa.Robot:
    """4 joints (the last two light: 0.4 and 0.05 kg) with ROUGH's friction in <dynamics> and a large rotor inertia on
    joint 2 (0.2 kg·m²)."""
    text = arm_urdf(4, masses=(4.0, 3.0, 0.4, 0.05), lengths=(0.3, 0.4, 0.15, 0.05))
    for j, (b, f) in enumerate(ROUGH, start=1):
        text = text.replace(f'<joint name="joint{j}" type="revolute">',
                            f'<joint name="joint{j}" type="revolute"><dynamics damping="{b}" friction="{f}"/>', 1)
    robot = pa.Robot.from_urdf_text(text, name="rough", friction=friction)
    theta = robot.parameters()
    theta[robot.layout.armature.start + 1] = 0.2
    return robot.with_parameters(theta)


def test_the_default_gains_meet_each_joints_friction_as_far_as_the_loop_resolves_it() -> None:
    """Per joint, written out: Slotine–Li's K_D,jj ≥ b_j and K_D,jj Λ ≥ f_j / 0.01 rad, computed torque's D̂ K1 ≥ b_j
    and D̂ K0 ≥ f_j / 0.01 rad (D̂ the mode's starting model at q0), each as far as half a 1 kHz loop resolves on the
    joint (Slotine–Li: K_D,jj ≤ 500/s times the least inertia the joint shows anywhere, here within 10 % of the least
    over 300 configurations; computed torque: K1 ≤ 500/s, K0 ≤ 500²/4): the wrist whose damping outweighs what a
    1 ms period can hold gets that much and no more; at those configurations every mode's fastest rate stays within
    what the step check asks of 1 kHz (rate · 1 ms ≤ 1); a model without friction keeps the bandwidth rule exactly."""
    robot = _rough_urdf_arm()
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(0.3, [0.0, 0.0, 0.02]))]
    q0 = np.array([0.2, 0.5, -0.6, 0.3])
    b, f = (np.array(x) for x in zip(*ROUGH, strict=True))
    draws = np.random.default_rng(7).uniform(-3.0, 3.0, (300, 4))
    least = np.min([1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q))) for q in [q0, *draws]], axis=0)
    for kind in ("slotine_li_bank", "mode_bank"):
        builder = ControllerBuilder(pa.ControllerSettings(kind=kind), robot, modes, q0=q0)  # type: ignore[arg-type]
        law = builder.build()
        for index, mode in enumerate(modes):
            d = np.diag(robot.with_parameters(0.8 * mode.robot.parameters()).mass_matrix(q0))  # the slot's θ̂(0)
            if kind == "slotine_li_bank":
                kd, lam = np.diag(law.gains[index].kd), np.diag(law.gains[index].lam)  # type: ignore[attr-defined]
                damping, stiffness, most = kd, kd * lam, 1.1 * 500.0 * least
                assert np.all(damping >= np.minimum(b, 0.9 * 500.0 * least) - 1e-12), (kind, damping)
                assert np.all(stiffness >= np.minimum(f / 0.01, 0.9 * 500.0 * least * lam) - 1e-9), (kind, stiffness)
            else:
                gains = law.gains[index]  # type: ignore[attr-defined]
                damping, stiffness, most = d * gains.k1, d * gains.k0, 500.0 * d
                assert np.all(damping >= np.minimum(b, 500.0 * d) * (1 - 1e-12)), (kind, damping)
                assert np.all(stiffness >= np.minimum(f / 0.01, 500.0**2 / 4.0 * d) * (1 - 1e-12)), (kind, stiffness)
            assert np.all(damping <= np.maximum(most, 10.0 * 1.25 * d)), (kind, damping)  # the cap, or the bandwidth
            if mode.name == "empty":  # joint4: D = 1.4·10⁻⁴ kg·m², b/D = 7·10³ 1/s (the part adds 1.5·10⁻³)
                assert damping[3] < 0.1 * b[3], (kind, damping)
            rates = [law.fastest_rate(index, mode.robot.mass_matrix(q))[0] for q in draws]
            assert max(rates) * 1e-3 <= 1.0, (kind, max(rates))
    bare = _rough_urdf_arm(friction=False)
    gains = ControllerBuilder(pa.ControllerSettings(kind="slotine_li_bank"), bare, [pa.Mode("empty", bare)],
                              q0=q0).passivity_gains()[0]
    start = bare.with_parameters(0.8 * bare.parameters())
    np.testing.assert_allclose(gains.kd, 10.0 * start.mass_matrix(q0), rtol=1e-12)
    np.testing.assert_allclose(gains.lam, 10.0 * np.eye(4), rtol=0.0)


def rough_mjcf(friction: bool = True) -> str:
    """An MJCF arm of our own with ROUGH's damping and frictionloss (or none), Menagerie-style: rotor armature on
    the first two joints (0.2 kg·m² on joint 2), actuator force ranges, an attachment site on a 0.2 kg wrist whose
    D/b (0.12 ms) is shorter than a 1 ms period."""
    def dynamics(j: int) -> str:
        b, f = ROUGH[j] if friction else (0.0, 0.0)
        return f'damping="{b}" frictionloss="{f}"'

    return f"""<mujoco model="rough_arm">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default><joint axis="0 1 0" range="-2.5 2.5"/></default>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="joint1" axis="0 0 1" {dynamics(0)} armature="0.1" actuatorfrcrange="-80 80"/>
      <inertial pos="0 0 0.1" mass="4" diaginertia="0.03 0.03 0.01"/>
      <body name="link2" pos="0 0 0.2">
        <joint name="joint2" {dynamics(1)} armature="0.2" actuatorfrcrange="-80 80"/>
        <inertial pos="0 0 0.17" mass="3" diaginertia="0.03 0.03 0.005"/>
        <body name="link3" pos="0 0 0.35">
          <joint name="joint3" {dynamics(2)} actuatorfrcrange="-30 30"/>
          <inertial pos="0 0 0.1" mass="1" diaginertia="0.004 0.004 0.001"/>
          <body name="link4" pos="0 0 0.2">
            <joint name="joint4" axis="0 0 1" {dynamics(3)} actuatorfrcrange="-10 10"/>
            <inertial pos="0 0.01 0.03" mass="0.2" diaginertia="2e-4 2e-4 1e-4"/>
            <site name="attachment_site" pos="0 0 0.06"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _rough_run(path: Path, kind: str, duration: float, learning: str | None = None) -> pa.Result:
    """The library's defaults on MuJoCo's plant of ``path``, the model from the same file with friction: empty and a
    0.5 kg part in turn every 2 s, a Fourier reference within 30 % of the ranges at most 1 rad/s, 1 kHz."""
    from piecewise_adaptive.reference import Fourier  # noqa: PLC0415
    from piecewise_adaptive.simulation.mujoco import simulate_on_mujoco  # noqa: PLC0415

    robot = pa.Robot.from_mjcf(path, friction=True)
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(0.5, [0.0, 0.0, 0.03]))]
    draft = Fourier.within_limits(robot, 0.5, 3, 0.3)
    scale = np.minimum(1.0, 1.0 / draft.bounds()[1])[:, None]
    reference = Fourier(0.5, draft.a * scale, draft.b * scale, draft.offset)
    settings = pa.ControllerSettings(kind=kind, learning=learning)  # type: ignore[arg-type]
    ctrl = pa.make_controller(robot=robot, modes=modes, settings=settings, reference=reference)
    q0, v0, _ = reference.evaluate(0.0)
    switches = [2.0 * k for k in range(int(duration / 2.0))]
    return simulate_on_mujoco(robot, modes, [modes[k % 2].name for k in range(len(switches))], switches, ctrl, q0, v0,
                              duration)


ROUGH_CASES = [
    pytest.param("slotine_li_bank", None, id="slotine_li_bank-default"),
    pytest.param("mode_bank", None, id="mode_bank-default"),
    pytest.param("slotine_li_bank", "gradient", id="slotine_li_bank-gradient"),
    pytest.param("mode_bank", "gradient", id="mode_bank-gradient"),
]


@pytest.mark.parametrize(("kind", "learning"), ROUGH_CASES)
@pytest.mark.slow
@pytest.mark.mutation
def test_the_defaults_hold_on_real_joint_friction_as_on_the_same_arm_without_it(
    kind: str, learning: str | None, tmp_path: Path,
) -> None:
    """issue 33's floors on an arm of our own (heavy damping, a large rotor inertia, light wrists), 12 s on MuJoCo:
    both runs complete, no sample clipped, the 3rd visit of each mode with the file's damping and frictionloss
    within 2× of the same arm without them. Measured, 3rd visits [mrad], rough / smooth: slotine_li_bank with the
    default (concurrent) learning 0.22 / 0.89–1.62, with gradient learning 4.8–5.0 / 9.9–11.8; mode_bank with the
    default 0.21–0.23 / 0.75, with gradient learning 4.4–5.2 / 22.9–23.1. With the friction feed-forward at q̇ (not
    q̇_r) the defaults gave 0.38 and 3.2–3.4 (mode_bank 4.3×), and at computed torque's q̇_r = q̇_d − (BᵀP)_v⁻¹(BᵀP)_q e
    (not the slow mode's λ) 1.9–2.0 (2.6×); the previous gains (K_D and K0, K1 from the inertia alone, Γ ∝ K_D or
    D²) gave mode_bank 21–89×. With
    gradient learning Slotine–Li's viscous estimates of the two light joints close at least a quarter of their 20 %
    gap to the file's values (measured 45 % and 35 %)."""
    pytest.importorskip("mujoco", reason="the [mujoco] extra")
    results = {}
    for friction in (True, False):
        path = tmp_path / f"rough_{friction}.xml"
        path.write_text(rough_mjcf(friction))
        results[friction] = _rough_run(path, kind, 12.0, learning)
        assert int(results[friction].saturations.sum()) == 0, (kind, friction)
    third = {f: [v.rms_error for v in r.visits() if v.number >= 3] for f, r in results.items()}
    assert len(third[True]) == len(third[False]) == 2
    for rough, smooth in zip(third[True], third[False], strict=True):
        assert rough <= 2.0 * smooth, (kind, third)
    if kind == "slotine_li_bank" and learning == "gradient":
        result = results[True]
        lay = pa.Robot.from_mjcf(tmp_path / "rough_True.xml", friction=True).layout
        assert lay.viscous is not None
        viscous = result.theta_hat[-1, 0, lay.viscous]
        closed = (viscous[2:] - 0.8 * np.array([2.0, 1.0])) / (0.2 * np.array([2.0, 1.0]))
        assert np.all(closed >= 0.25), closed
