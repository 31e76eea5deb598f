"""The representation floor of tisph.analysis.exact_motion: the density sums of particles moved by the exact flow
(docs/second_order.md S17). NumPy only: no Taichi runtime."""
import numpy as np

from tisph.analysis.exact_motion import density_floors, implosion_floors, kernel_sum, planar_flow_map


def test_flow_map_of_a_uniform_compression():
    # Given a gas of density 1 on 0 <= s <= 1 whose point s = 1 stays put and which is at density 2 on s > 0.5
    # at time t (half its length), Then mass conservation moves the element at S to s = (1 + S) / 2, to within
    # half a sample's mass at the jump (1 / 4e5 of the length: 1.3e-6)
    S = np.linspace(0.0, 1.0, 101)
    s = planar_flow_map(S, lambda q: np.ones_like(q), lambda q: np.where(q > 0.5, 2.0, 1.0), hi=1.0)
    assert np.max(np.abs(s - 0.5 * (1.0 + S))) < 2e-6


def test_kernel_sum_of_a_uniform_lattice_is_its_density():
    # Given a square lattice of spacing dx and masses dx^2 (density 1) and h = 1.3 dx, the implosion's,
    dx = 0.01
    ax = (np.arange(41) + 0.5) * dx
    X = np.stack([a.ravel() for a in np.meshgrid(ax, ax, indexing="ij")], axis=1)
    centre = np.array([20 * 41 + 20])
    rho = kernel_sum(X, np.full(len(X), dx * dx), 1.3 * dx, centre, "gaussian")
    rho_tc = kernel_sum(X, np.full(len(X), dx * dx), 1.3 * dx, centre, "gaussian-tc")
    # Then each sum is its kernel's integral over the support: 1 - exp(-9) for the paper's Gaussian, truncated at
    # 3h, and 1 for gaussian-tc, normalised over it; to within 5e-5, less than half the cut's own size e^-9 =
    # 1.2e-4: the lattice samples the cut at q = 3 (a jump of the paper's Gaussian, a kink of gaussian-tc) with an
    # error of that order (measured -2.9e-5 and +2.1e-5; the smooth part's sampling error is ~exp(-(pi h/dx)^2),
    # 1e-7). gaussian-tc's +2.1e-5 is what the implosion's runs read in the gas the waves have not reached.
    assert abs(rho[0] - (1.0 - np.exp(-9.0))) < 5e-5
    assert abs(rho_tc[0] - 1.0) < 5e-5


def test_a_gas_at_rest_keeps_both_estimates_at_its_density():
    # Given a uniform gas at rest (the identity flow map), Then eq. (1) and the energy-weighted sum both give its
    # density (to the lattice's sampling of the kernel's cut, as above)
    dx = 0.01
    ax = (np.arange(41) + 0.5) * dx
    X = np.stack([a.ravel() for a in np.meshgrid(ax, ax, indexing="ij")], axis=1)
    targets = np.array([20 * 41 + 20, 18 * 41 + 23])
    exact = lambda s: (np.full_like(s, 0.5), np.zeros_like(s), np.full_like(s, 0.3))  # noqa: E731
    s, rho_e, rho_m, rho_u = density_floors(X, np.full(len(X), 0.5 * dx * dx), 1.3 * dx, np.ones(2) / np.sqrt(2),
                                            lambda S: S, exact, targets, 1.4)
    assert np.all(np.abs(rho_m / 0.5 - 1) < 2e-4) and np.all(np.abs(rho_u / 0.5 - 1) < 2e-4)


def implosion_floor(n):
    """(L1 of eq. 1, L1 of the energy-weighted density) on the implosion's diagonal, window 0.05 < s < 0.25, for
    the scene's lattice moved by the exact planar flow to t = 0.05."""
    s, rho_e, rho_m, rho_u = implosion_floors(n, 0.05)
    win = (s > 0.05) & (s < 0.25)
    return np.abs(rho_m - rho_e)[win].mean(), np.abs(rho_u - rho_e)[win].mean()


def test_implosion_floor_is_first_order_and_the_energy_sum_halves_it():
    # Given the implosion's lattice moved by the exact planar flow to t = 0.05 (its diagonal before the shock
    # reaches the corner) at n = 61 and 121,
    m61, u61 = implosion_floor(61)
    m121, u121 = implosion_floor(121)
    print(f"floor eq. (1) {m61:.5f} / {m121:.5f}, energy-weighted {u61:.5f} / {u121:.5f}")
    # Then eq. (1)'s error, most of it at the contact (an 8:1 mass jump it smooths over the kernel: L1 ~ h), falls
    # by a factor near 2 when h halves (measured 2.34; between 1.6 and 3 allows the few particles at the
    # contact to sit differently against it at each n),
    assert 1.6 < m61 / m121 < 3.0
    # and the energy-weighted sum, whose pressure does not jump at the contact, is below eq. (1)'s at both n
    # (measured 0.68x, 0.54x)
    assert u61 < 0.8 * m61 and u121 < 0.8 * m121
