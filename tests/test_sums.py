"""Order-independent neighbour sums (tisph/core/sums.py): the fixed-point sum does not depend on the order of
its terms, follows the float sum to its stated precision, rescales itself, and lets a NaN through."""
import numpy as np
import pytest
import taichi as ti

from tisph.core.sums import PairSums

N_TERMS = 64


@pytest.fixture(scope="module")
def summer(cpu64):
    """A kernel summing rows of terms (scalar and 2-vector) in a given order, with exact or float sums."""
    made = {}

    def run(exact, terms, vec_terms, order):
        key = exact
        if key not in made:
            sums = PairSums(exact, dict(s=(), v=(2,)))
            t = ti.field(float, shape=(4, N_TERMS))
            tv = ti.Vector.field(2, float, shape=(4, N_TERMS))
            o = ti.field(ti.i32, shape=(4, N_TERMS))
            out = ti.field(float, shape=4)
            outv = ti.Vector.field(2, float, shape=4)

            @ti.kernel
            def k():
                sums.reset()
                for i in range(4):
                    acc = sums.zero()
                    for q in range(N_TERMS):
                        sums.add(acc, "s", t[i, o[i, q]])
                        sums.add(acc, "v", tv[i, o[i, q]])
                    out[i] = sums.value(acc, "s")
                    outv[i] = sums.value(acc, "v")
            made[key] = (sums, t, tv, o, out, outv, k)
        sums, t, tv, o, out, outv, k = made[key]
        t.from_numpy(terms)
        tv.from_numpy(vec_terms)
        o.from_numpy(order.astype(np.int32))
        k()
        reruns = 0
        while sums.settle():
            k()
            reruns += 1
        return out.to_numpy(), outv.to_numpy(), reruns

    return run


def _terms(seed, scale=1.0):
    rng = np.random.default_rng(seed)
    # magnitudes over 6 decades and both signs, like pressure-force terms across a shock
    terms = scale * rng.standard_normal((4, N_TERMS)) * 10.0 ** rng.uniform(-6, 0, (4, N_TERMS))
    return terms, np.stack([terms, -0.5 * terms[:, ::-1]], axis=-1)


def test_exact_sum_is_the_same_in_every_order(summer):
    # Given 4 rows of 64 terms, summed in their own order and in 5 random permutations of it
    terms, vec = _terms(1)
    ident = np.tile(np.arange(N_TERMS), (4, 1))
    ref, refv, _ = summer(True, terms, vec, ident)
    rng = np.random.default_rng(2)
    for _ in range(5):
        perm = np.stack([rng.permutation(N_TERMS) for _ in range(4)])
        s, sv, _ = summer(True, terms, vec, perm)
        # Then the exact sums are bitwise equal (integer addition is associative)
        assert np.array_equal(s, ref) and np.array_equal(sv, refv)
    # while float sums of the same terms differ in the last bits for some order (what exact sums remove)
    diffs = [np.abs(summer(False, terms, vec, np.stack([rng.permutation(N_TERMS) for _ in range(4)]))[0]
                    - summer(False, terms, vec, ident)[0]).max() for _ in range(5)]
    assert max(diffs) > 0.0


def test_exact_sum_matches_the_float_sum_to_its_resolution(summer):
    # Given terms whose largest magnitude is M, the exact sum resolves M 2^-48 per term (truncation): the
    # sum of 64 terms is within 64 M 2^-48 of the (more precise) float sum, plus the float sum's own round-off
    for scale in (1e-30, 1.0, 1e30):  # units follow the terms over 60 decades
        terms, vec = _terms(3, scale)
        ident = np.tile(np.arange(N_TERMS), (4, 1))
        s, sv, reruns = summer(True, terms, vec, ident)
        exact = terms.astype(np.longdouble).sum(axis=1)
        tol = N_TERMS * np.abs(terms).max() * 2.0 ** -47
        assert np.all(np.abs(s - exact) <= tol), (scale, s - exact, tol)
        assert np.all(np.abs(sv[:, 0] - exact) <= tol)
        assert reruns <= 1   # the units follow a 1e30 jump in one re-run


def test_a_nan_term_makes_the_sum_nan(summer):
    # Given one NaN term in row 2 (and an inf in row 3)
    terms, vec = _terms(4)
    terms[2, 7] = np.nan
    terms[3, 9] = np.inf
    s, _, _ = summer(True, terms, vec, np.tile(np.arange(N_TERMS), (4, 1)))
    # Then those rows read NaN (the failure check sees them) and the others stay finite
    assert np.isnan(s[2]) and np.isnan(s[3])
    assert np.all(np.isfinite(s[:2]))


def test_f64_terms_round_to_the_nearest_unit_and_oddly(summer):
    # Given rows whose largest term is 1.0 (so the unit is 2^-48: the largest term is 2^48 units) and 63 terms of
    # 0.75 units, and the same rows negated
    unit = 2.0 ** -48
    terms = np.full((4, N_TERMS), 0.75 * unit)
    terms[:, 0] = 1.0
    terms[2:] *= -1.0
    vec = np.stack([terms, -terms], axis=-1)
    s, sv, _ = summer(True, terms, vec, np.tile(np.arange(N_TERMS), (4, 1)))
    # Then each small term counts as one whole unit (rounding to nearest; truncation would drop all 63), and a
    # negated term as minus one (an odd rounding: t and -t give opposite integers, so pair terms cancel exactly)
    want = 1.0 + 63 * unit
    assert np.array_equal(s, [want, want, -want, -want])
    assert np.array_equal(sv[:, 0], s) and np.array_equal(sv[:, 1], -s)
