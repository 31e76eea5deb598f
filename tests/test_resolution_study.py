"""The implosion resolution study's records (tisph/studies/implosion_resolution.py): the closest pair, where it
is and how close in local spacings."""
import numpy as np
import pytest

from tisph.studies.implosion_resolution import closest_pair_indices, run_one


@pytest.mark.parametrize("lattice", [False, True])
def test_closest_pair_indices_is_brute_force(lattice):
    # Given points in 2D, random or on a lattice with columns of equal x (the implosion's start), one pair moved
    # close together,
    rng = np.random.default_rng(3)
    if lattice:
        g = (np.arange(20) + 0.5) / 20
        x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    else:
        x = rng.uniform(0.0, 1.0, (400, 2))
    x[17] = x[230] + [4e-5, -3e-5]
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=-1)
    np.fill_diagonal(d2, np.inf)
    d = np.sqrt(d2.min())
    # When the pair at the closest distance d is looked for by the sweep,
    i, j = closest_pair_indices(x, d)
    # Then it is a pair at distance d (the brute-force minimum, to round-off), and none is found closer than d
    assert {i, j} == {17, 230} and abs(np.sqrt(d2[i, j]) - d) <= 1e-15
    assert closest_pair_indices(x, 0.99 * d) is None


def test_a_run_records_where_its_closest_pair_is(cpu64, tmp_path):
    # Given the study's run of the implosion at n = 21 to t = 0.1 (two outputs),
    row = run_one("riemann", 21, 0.1, 0.05, tmp_path / "fields.npz")
    assert row["status"] == "completed" and len(row["times"]) == 2
    # Then every output records the closest pair's midpoint inside the box and its distance in local spacings,
    # which for the start's lattice-like state is of the order of one spacing (0.3 to 3: compressed or not)
    for at, loc, c in zip(row["closest_at"], row["closest_local"], row["closest"]):
        assert at is not None and all(0.0 <= v <= 0.3 for v in at)
        assert 0.3 < loc < 3.0 and c > 0.0
