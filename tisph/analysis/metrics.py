"""Error and diagnostic metrics, defined ONCE for the whole tisph project.

Every test, benchmark and report computes these quantities with the functions
below, so that numbers quoted anywhere in the project mean the same thing:

* ``l1_error``        -- mean absolute error against an exact profile (1D);
* ``contact_blip``    -- pressure over/undershoot at a contact discontinuity;
* ``relative_change`` -- drift of a conserved quantity (mass, momentum, energy);
* ``symmetry_error``  -- departure from x <-> y mirror symmetry of a 2D field;
* ``fit_order``       -- observed convergence order p in err ~ n^-p.

Pure NumPy; positions may be given as (N,) or (N, 1) arrays in 1D.
"""
import numpy as np


def _positions_1d(x):
    """Return 1D positions as a flat (N,) array; accepts (N,) or (N, 1)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 2 and x.shape[1] == 1:
        return x[:, 0]
    if x.ndim != 1:
        raise ValueError(f"expected 1D positions of shape (N,) or (N, 1), got {x.shape}")
    return x


def l1_error(x, q, q_exact, window=None):
    """Mean of |q - q_exact| over the particles with window[0] < x < window[1].

    All particles are used when ``window`` is None.  This is the particle
    (not volume-weighted) L1 norm used for every shock-tube error in the
    project.  Raises ValueError if the window contains no particle.
    """
    x = _positions_1d(x)
    err = np.abs(np.asarray(q, dtype=float).ravel() - np.asarray(q_exact, dtype=float).ravel())
    if err.shape != x.shape:
        raise ValueError("x, q and q_exact must have the same number of particles")
    if window is not None:
        err = err[(x > window[0]) & (x < window[1])]
    if err.size == 0:
        raise ValueError(f"no particle inside window {window}")
    return float(err.mean())


def contact_blip(x, p, h, x_contact, p_star):
    """Pressure blip at a contact: ((max p - p*)/p*, (min p - p*)/p*).

    Taken over the particles with |x - x_contact| < 4 h, where h is the
    smoothing length (scalar or per-particle array).  The exact pressure is
    continuous (= p*) across a contact, so both numbers are 0 for a perfect
    scheme; ``over`` > 0 is an overshoot, ``under`` < 0 an undershoot.
    Returns (nan, nan) if no particle lies in the window.
    """
    x = _positions_1d(x)
    p = np.asarray(p, dtype=float).ravel()
    h = np.asarray(h, dtype=float)
    h = h.ravel() if h.ndim else h
    near = np.abs(x - x_contact) < 4.0 * h
    if not near.any():
        return float("nan"), float("nan")
    return float((p[near].max() - p_star) / p_star), float((p[near].min() - p_star) / p_star)


def relative_change(q0, q1, scale=None):
    """Relative drift |q1 - q0| / |scale| of a conserved quantity.

    ``scale`` defaults to q0.  Scalars or vectors (e.g. total momentum) are
    accepted; for vectors |.| is the Euclidean norm.  If the scale is zero
    (e.g. zero initial momentum) the absolute change |q1 - q0| is returned.
    """
    q0 = np.asarray(q0, dtype=float)
    change = float(np.linalg.norm(np.ravel(np.asarray(q1, dtype=float) - q0)))
    denom = float(np.linalg.norm(np.ravel(q0 if scale is None else np.asarray(scale, dtype=float))))
    return change / denom if denom > 0.0 else change


def _cluster_ids(values, d):
    """Integer labels for values: sorted neighbours closer than d share a label.

    Gap-based clustering is immune to the rounding-boundary problem of
    np.round: two copies of a lattice coordinate that differ by round-off
    always get the same label, provided the lattice spacing exceeds d.
    """
    order = np.argsort(values, kind="stable")
    labels = np.empty(values.size, dtype=np.int64)
    labels[order] = np.concatenate(([0], np.cumsum(np.diff(values[order]) > d)))
    return labels


def symmetry_error(x, q, tol=1e-9):
    """Mirror-symmetry error max_i |q_i - q_m(i)| / max |q| for 2D particles.

    m(i) is the particle located at the mirror image (x_i1, x_i0) of particle
    i under the reflection x <-> y.  Matching is O(N log N): all coordinates
    of both axes are clustered together (neighbours in sorted order closer
    than d = tol * L join the same cluster, L = max(max|x|, box extent)), each
    particle gets an integer key (cluster(x0), cluster(x1)), and the mirror
    key (cluster(x1), cluster(x0)) is looked up with np.searchsorted.  Round-off
    in the positions up to d is therefore tolerated.

    Returns 0.0 for an exactly symmetric field (and for q == 0).  Raises
    ValueError if positions are not (N, 2), if two particles coincide, or if
    some particle has no mirror partner within d (lattice not symmetric).
    """
    x = np.asarray(x, dtype=float)
    q = np.asarray(q, dtype=float).ravel()
    if x.ndim != 2 or x.shape[1] != 2 or q.shape != (x.shape[0],):
        raise ValueError("symmetry_error needs positions (N, 2) and a field (N,)")
    scale = max(np.abs(x).max(), np.ptp(x, axis=0).max()) or 1.0
    d = tol * scale
    ids = _cluster_ids(x.ravel(), d).reshape(-1, 2)
    n_ids = ids.max() + 1
    key = ids[:, 0] * n_ids + ids[:, 1]
    mirror_key = ids[:, 1] * n_ids + ids[:, 0]
    by_key = np.argsort(key)
    sorted_key = key[by_key]
    if np.any(np.diff(sorted_key) == 0):
        raise ValueError("two particles share the same position (within tol)")
    slot = np.minimum(np.searchsorted(sorted_key, mirror_key), key.size - 1)
    partner = by_key[slot]
    if np.any(sorted_key[slot] != mirror_key) or np.abs(x[partner] - x[:, ::-1]).max() > d:
        raise ValueError(f"lattice is not x<->y symmetric: some particle has no "
                         f"mirror partner within {d:.3g}")
    q_max = np.abs(q).max()
    diff = np.abs(q - q[partner]).max()
    return float(diff / q_max) if q_max > 0.0 else float(diff)


def fit_order(n, err):
    """Observed convergence order p, assuming err ~ C n^-p.

    n is the resolution (e.g. particles per unit length, so larger is finer),
    err the error at each resolution.  Returns p = -slope of the least-squares
    line through (log n, log err), i.e. the slope of log(err) against log(1/n).
    First-order convergence gives p = 1, second-order p = 2.
    """
    n = np.asarray(n, dtype=float).ravel()
    err = np.asarray(err, dtype=float).ravel()
    if n.size < 2 or n.shape != err.shape or np.any(n <= 0) or np.any(err <= 0):
        raise ValueError("fit_order needs >= 2 positive (n, err) pairs of equal length")
    slope = np.polyfit(np.log(n), np.log(err), 1)[0]
    return float(-slope)
