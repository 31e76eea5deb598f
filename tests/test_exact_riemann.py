"""Tests for tisph.analysis.exact_riemann (Toro 2009, ch. 4)."""
import numpy as np
import pytest

from tisph.analysis.exact_riemann import ExactRiemann, sample

GAMMA = 1.4
MG_LEFT, MG_RIGHT = (1.0, 0.0, 1.0), (0.25, 0.0, 0.1795)   # Monaghan & Gingold (1983)
# Reference values are quoted to 6 significant figures, so 1e-5 relative is
# the precision of the reference itself.
REF_RTOL = 1e-5


def mirrored(state):
    """The state seen in the mirror x -> -x: same rho, p; velocity flipped."""
    rho, v, p = state
    return rho, -v, p


def test_monaghan_gingold_star_state_and_waves():
    # Given the Monaghan & Gingold shock tube with gamma = 1.4, x0 = 0
    solver = ExactRiemann(MG_LEFT, MG_RIGHT, gamma=GAMMA, x0=0.0)
    # When the wave positions at t = 0.2 are requested
    waves = solver.wave_positions(0.2)
    # Then star state, shock speed and wave positions match the reference
    # (tolerance REF_RTOL = precision of the 6-figure reference numbers)
    assert solver.p_star == pytest.approx(0.429346, rel=REF_RTOL)
    assert solver.u_star == pytest.approx(0.673103, rel=REF_RTOL)
    assert solver.rho_star_left == pytest.approx(0.546663, rel=REF_RTOL)
    assert solver.rho_star_right == pytest.approx(0.457328, rel=REF_RTOL)
    assert waves["right_shock_speed"] == pytest.approx(1.48474, rel=REF_RTOL)
    assert waves["left_shock_speed"] is None
    assert waves["left_head"] == pytest.approx(-0.236643, rel=REF_RTOL)
    assert waves["left_tail"] == pytest.approx(-0.0750985, rel=REF_RTOL)
    assert waves["contact"] == pytest.approx(0.134621, rel=REF_RTOL)
    assert waves["right_tail"] == pytest.approx(0.296949, rel=REF_RTOL)
    assert waves["right_head"] == pytest.approx(0.296949, rel=REF_RTOL)


@pytest.mark.parametrize("left, right, p_star, u_star", [
    ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.303130, 0.927453),      # Sod, Toro test 1
    ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 460.894, 19.5975),      # Toro test 3
])
def test_standard_problems_star_state(left, right, p_star, u_star):
    # Given a standard test of Toro (2009), table 4.1
    # When the star state is computed
    solver = ExactRiemann(left, right, gamma=GAMMA)
    # Then p* and u* match the 6-figure table (REF_RTOL = reference precision)
    assert solver.p_star == pytest.approx(p_star, rel=REF_RTOL)
    assert solver.u_star == pytest.approx(u_star, rel=REF_RTOL)


def test_123_problem_two_rarefactions():
    # Given the symmetric 123 problem (Toro test 2), two strong rarefactions
    # When the star state is computed
    solver = ExactRiemann((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), gamma=GAMMA)
    waves = solver.wave_positions(0.15)
    # Then p* matches the table to REF_RTOL (reference precision) and u* = 0
    # to 1e-8 absolute (a relative tolerance is meaningless at 0; 1e-8 is far
    # above round-off of O(1) velocities and far below any physical effect)
    assert solver.p_star == pytest.approx(0.00189387, rel=REF_RTOL)
    assert solver.u_star == pytest.approx(0.0, abs=1e-8)
    assert waves["left_shock_speed"] is None and waves["right_shock_speed"] is None


def test_swapping_sides_mirrors_the_solution():
    # Given the M&G problem and its mirror image (sides swapped, velocities flipped)
    solver = ExactRiemann(MG_LEFT, MG_RIGHT, gamma=GAMMA)
    mirror = ExactRiemann(mirrored(MG_RIGHT), mirrored(MG_LEFT), gamma=GAMMA)
    x = np.linspace(-0.5, 0.5, 1000)      # even count: no point exactly on a wave
    # When both are sampled at t = 0.2, the mirror at -x
    rho, v, p = solver.sample(x, 0.2)
    rho_m, v_m, p_m = mirror.sample(-x, 0.2)
    # Then p*, rho* agree, u* flips and the profiles are mirror images.
    # 1e-10 relative: only round-off (summation order) differs, Newton is
    # converged to 1e-12 and the fan powers amplify round-off by < 100.
    assert mirror.p_star == pytest.approx(solver.p_star, rel=1e-10)
    assert mirror.u_star == pytest.approx(-solver.u_star, rel=1e-10)
    assert mirror.rho_star_left == pytest.approx(solver.rho_star_right, rel=1e-10)
    np.testing.assert_allclose(rho_m, rho, rtol=1e-10)
    np.testing.assert_allclose(v_m, -v, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(p_m, p, rtol=1e-10)


def test_left_shock_wave_positions_convention():
    # Given the mirrored M&G problem, which has a left-moving shock
    mirror = ExactRiemann(mirrored(MG_RIGHT), mirrored(MG_LEFT), gamma=GAMMA)
    # When the wave positions at t = 0.2 are requested
    waves = mirror.wave_positions(0.2)
    # Then head == tail == shock position on the left, and the right wave is a
    # rarefaction (REF_RTOL: the reference numbers have 6 figures)
    assert waves["left_head"] == waves["left_tail"]
    assert waves["left_head"] == pytest.approx(-0.296949, rel=REF_RTOL)
    assert waves["left_shock_speed"] == pytest.approx(-1.48474, rel=REF_RTOL)
    assert waves["right_shock_speed"] is None
    assert waves["right_tail"] == pytest.approx(0.0750985, rel=REF_RTOL)
    assert waves["right_head"] == pytest.approx(0.236643, rel=REF_RTOL)


def test_sample_far_field_and_star_states():
    # Given the M&G problem at t = 0.2 (waves between x = -0.24 and 0.30)
    solver = ExactRiemann(MG_LEFT, MG_RIGHT, gamma=GAMMA)
    # When sampled far left, between tail and contact, between contact and
    # shock, and far right
    rho, v, p = solver.sample(np.array([-1.0, 0.0, 0.2, 1.0]), 0.2)
    # Then the undisturbed and star states are returned exactly (pure copies)
    np.testing.assert_array_equal(rho, [1.0, solver.rho_star_left, solver.rho_star_right, 0.25])
    np.testing.assert_array_equal(v, [0.0, solver.u_star, solver.u_star, 0.0])
    np.testing.assert_array_equal(p, [1.0, solver.p_star, solver.p_star, 0.1795])


def test_sample_at_t0_is_initial_step_and_wrapper_agrees():
    # Given the M&G problem with x0 = 0.1
    solver = ExactRiemann(MG_LEFT, MG_RIGHT, gamma=GAMMA, x0=0.1)
    x = np.array([-0.5, 0.1, 0.10001, 0.5])
    # When sampled at t = 0 and, via the wrapper, at t = 0.1
    rho0, _, p0 = solver.sample(x, 0.0)
    # Then x <= x0 is left, x > x0 right, and the wrapper is identical (exact
    # equality: the same code path runs)
    np.testing.assert_array_equal(rho0, [1.0, 1.0, 0.25, 0.25])
    np.testing.assert_array_equal(p0, [1.0, 1.0, 0.1795, 0.1795])
    for a, b in zip(sample(MG_LEFT, MG_RIGHT, GAMMA, x, 0.1, x0=0.1), solver.sample(x, 0.1)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("left, right, side", [
    (MG_LEFT, MG_RIGHT, "left"),                         # left fan
    ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), "right"),        # right fan of 123 problem
])
def test_rarefaction_fan_is_continuous_and_isentropic(left, right, side):
    # Given a problem with a rarefaction on the given side, at t = 0.2
    solver = ExactRiemann(left, right, gamma=GAMMA)
    t = 0.2
    waves = solver.wave_positions(t)
    head, tail = waves[f"{side}_head"], waves[f"{side}_tail"]
    outer, star_rho = (left, solver.rho_star_left) if side == "left" else (right, solver.rho_star_right)
    inward = 1.0 if side == "left" else -1.0     # direction from head into the fan
    eps = 1e-9
    # When sampled inside the fan and just inside its head and tail
    x_fan = np.sort(np.linspace(head, tail, 203)[1:-1])
    rho, v, p = solver.sample(x_fan, t)
    rho_edges, v_edges, p_edges = solver.sample(
        np.array([head + inward * eps, tail - inward * eps]), t)
    # Then p / rho^gamma is constant (= outer state) to 1e-10 relative: the
    # fan formula is isentropic by construction, so only round-off remains
    entropy = outer[2] / outer[0] ** GAMMA
    np.testing.assert_allclose(p / rho ** GAMMA, entropy, rtol=1e-10)
    # And the fan joins the outer and star states continuously: at distance
    # eps = 1e-9 the mismatch is < 1e-7 (fan gradients are O(1/t) = O(10))
    np.testing.assert_allclose(rho_edges, [outer[0], star_rho], atol=1e-7)
    np.testing.assert_allclose(v_edges, [outer[1], solver.u_star], atol=1e-7)
    np.testing.assert_allclose(p_edges, [outer[2], solver.p_star], atol=1e-7)
    # And v increases with x through the fan (dv/dx = 2/((gamma+1) t) > 0 in
    # Toro eqs. 4.56/4.63; no tolerance needed for a strict sign check)
    assert np.all(np.diff(v) > 0.0)


def test_shock_satisfies_rankine_hugoniot():
    # Given Toro's strong-shock test 3, with a right-moving shock
    solver = ExactRiemann((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), gamma=GAMMA)
    s = solver.wave_positions(1.0)["right_shock_speed"]
    rho_r, u_r, p_r = 1.0, 0.0, 0.01
    rho_s, u_s, p_s = solver.rho_star_right, solver.u_star, solver.p_star
    # When the mass and momentum fluxes across the shock are compared in its frame
    mass = (rho_r * (u_r - s), rho_s * (u_s - s))
    momentum = (rho_r * (u_r - s) ** 2 + p_r, rho_s * (u_s - s) ** 2 + p_s)
    # Then they are equal to 1e-10 relative (exact jump relations; p* is
    # converged to 1e-12, so only round-off remains)
    assert mass[1] == pytest.approx(mass[0], rel=1e-10)
    assert momentum[1] == pytest.approx(momentum[0], rel=1e-10)


def test_vacuum_generating_data_raise():
    # Given states receding faster than the pressure-positivity limit (Toro eq. 4.40)
    # When the solver is built / Then a ValueError explains that vacuum forms
    with pytest.raises(ValueError, match="vacuum"):
        ExactRiemann((1.0, -5.0, 0.4), (1.0, 5.0, 0.4), gamma=GAMMA)


def test_internal_energy_helper():
    # Given rho = 2, p = 0.8 and gamma = 1.4
    solver = ExactRiemann(MG_LEFT, MG_RIGHT, gamma=GAMMA)
    # When u = p / ((gamma - 1) rho) is evaluated / Then it is 1.0
    # (1e-14: a single division, round-off only)
    assert solver.internal_energy(2.0, 0.8) == pytest.approx(1.0, rel=1e-14)
