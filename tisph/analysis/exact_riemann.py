"""Exact Riemann solver for the 1D Euler equations of an ideal (gamma-law) gas.

Pure NumPy reference solution used to verify the SPH shock runs.  Everything
follows E. F. Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics",
3rd ed., Springer 2009, chapter 4 (equation numbers below refer to that book):

* pressure function f(p) = f_L(p) + f_R(p) + (u_R - u_L) = 0, eqs. (4.5)-(4.8);
* Newton iteration for p*, derivative eq. (4.37), stopping rule eq. (4.44);
* initial guess from the PVRS / two-rarefaction / two-shock approximations,
  section 4.3.2, eqs. (4.46)-(4.48);
* pressure-positivity (no vacuum) condition, eq. (4.40);
* star velocity eq. (4.9), star densities and wave speeds eqs. (4.50)-(4.62);
* sampling of the self-similar solution including fans, section 4.5,
  eqs. (4.56) and (4.63).

The vacuum case is not supported: a ValueError is raised instead.
"""
import numpy as np

_TOL = 1e-12       # relative change of p between Newton iterates, eq. (4.44)
_MAX_ITER = 100    # Newton converges in < 10 iterations for all standard tests


def internal_energy(rho, p, gamma):
    """Specific internal energy u = p / ((gamma - 1) rho): ideal-gas EOS (Toro 2009, section 3.1)."""
    return np.asarray(p) / ((gamma - 1.0) * np.asarray(rho))


class ExactRiemann:
    """Exact solution of the Riemann problem for the ideal-gas Euler equations.

    Parameters
    ----------
    left, right : (rho, velocity, p) tuples of the initial states.
    gamma : ratio of specific heats.
    x0 : position of the initial discontinuity.

    After construction ``p_star``, ``u_star``, ``rho_star_left`` and
    ``rho_star_right`` hold the star-region state (Toro 2009, section 4.2-4.4).
    """

    def __init__(self, left, right, gamma=1.4, x0=0.0):
        self.left = tuple(float(v) for v in left)
        self.right = tuple(float(v) for v in right)
        self.gamma = float(gamma)
        self.x0 = float(x0)
        for rho, _, p in (self.left, self.right):
            if rho <= 0.0 or p <= 0.0:
                raise ValueError("initial densities and pressures must be positive")
        self._a_left = self._sound_speed(self.left)
        self._a_right = self._sound_speed(self.right)
        self._check_no_vacuum()
        self.p_star = self._solve_p_star()
        f_l, _ = self._pressure_function(self.p_star, self.left, self._a_left)
        f_r, _ = self._pressure_function(self.p_star, self.right, self._a_right)
        # Star velocity, Toro eq. (4.9).
        self.u_star = 0.5 * (self.left[1] + self.right[1]) + 0.5 * (f_r - f_l)
        self.rho_star_left = self._star_density(self.left)
        self.rho_star_right = self._star_density(self.right)

    # ------------------------------------------------------------------ solver
    def _sound_speed(self, state):
        """Ideal-gas sound speed a = sqrt(gamma p / rho) (Toro 2009, section 3.1)."""
        rho, _, p = state
        return np.sqrt(self.gamma * p / rho)

    def _check_no_vacuum(self):
        """Pressure-positivity condition (Toro eq. 4.40): (Delta u)_crit > u_R - u_L."""
        du_crit = 2.0 * (self._a_left + self._a_right) / (self.gamma - 1.0)
        if du_crit <= self.right[1] - self.left[1]:
            raise ValueError(
                "pressure-positivity condition (Toro eq. 4.40) violated: the "
                "initial data generate vacuum, which this solver does not handle")

    def _pressure_function(self, p, state, a):
        """f_K(p) and f_K'(p) for K = L, R (Toro eqs. 4.6-4.8 and 4.37).

        Shock branch (p > p_K): f_K = (p - p_K) sqrt(A_K / (p + B_K)),
        A_K = 2 / ((gamma+1) rho_K), B_K = (gamma-1)/(gamma+1) p_K.
        Rarefaction branch (p <= p_K):
        f_K = 2 a_K/(gamma-1) [(p/p_K)^((gamma-1)/(2 gamma)) - 1].
        """
        g = self.gamma
        rho_k, _, p_k = state
        if p > p_k:
            a_k = 2.0 / ((g + 1.0) * rho_k)
            b_k = (g - 1.0) / (g + 1.0) * p_k
            root = np.sqrt(a_k / (p + b_k))
            return (p - p_k) * root, root * (1.0 - 0.5 * (p - p_k) / (b_k + p))
        ratio = p / p_k
        f = 2.0 * a / (g - 1.0) * (ratio ** ((g - 1.0) / (2.0 * g)) - 1.0)
        df = ratio ** (-(g + 1.0) / (2.0 * g)) / (rho_k * a)
        return f, df

    def _initial_guess(self):
        """Adaptive starting value for Newton (Toro section 4.3.2, eqs. 4.46-4.48).

        PVRS estimate (4.47) if it lies between p_L and p_R, otherwise the
        two-rarefaction (4.46) or two-shock (4.48) estimate.
        """
        g = self.gamma
        (rho_l, u_l, p_l), (rho_r, u_r, p_r) = self.left, self.right
        a_l, a_r = self._a_left, self._a_right
        p_pv = 0.5 * (p_l + p_r) - 0.125 * (u_r - u_l) * (rho_l + rho_r) * (a_l + a_r)
        p_pv = max(p_pv, 0.0)
        if min(p_l, p_r) <= p_pv <= max(p_l, p_r):
            return p_pv
        if p_pv < min(p_l, p_r):
            z = (g - 1.0) / (2.0 * g)
            num = a_l + a_r - 0.5 * (g - 1.0) * (u_r - u_l)
            return (num / (a_l / p_l ** z + a_r / p_r ** z)) ** (1.0 / z)
        g_l = np.sqrt(2.0 / ((g + 1.0) * rho_l) / (p_pv + (g - 1.0) / (g + 1.0) * p_l))
        g_r = np.sqrt(2.0 / ((g + 1.0) * rho_r) / (p_pv + (g - 1.0) / (g + 1.0) * p_r))
        return (g_l * p_l + g_r * p_r - (u_r - u_l)) / (g_l + g_r)

    def _solve_p_star(self):
        """Newton-Raphson for f(p) = 0 (Toro eqs. 4.5, 4.37, 4.44).

        f is monotone increasing and concave (Toro section 4.3.1), so Newton
        converges from any positive start; an iterate that would be
        non-positive is replaced by half the previous one (positivity floor).
        """
        du = self.right[1] - self.left[1]
        p = self._initial_guess()
        for _ in range(_MAX_ITER):
            f_l, df_l = self._pressure_function(p, self.left, self._a_left)
            f_r, df_r = self._pressure_function(p, self.right, self._a_right)
            p_new = p - (f_l + f_r + du) / (df_l + df_r)
            if p_new <= 0.0:
                p_new = 0.5 * p
            change = 2.0 * abs(p_new - p) / (p_new + p)
            p = p_new
            if change < _TOL:
                return p
        raise RuntimeError("Newton iteration for p* did not converge")

    def _star_density(self, state):
        """rho*_K behind a shock (Toro eqs. 4.50, 4.57) or a rarefaction (4.53, 4.60)."""
        g = self.gamma
        rho_k, _, p_k = state
        ratio = self.p_star / p_k
        if self.p_star > p_k:
            gm = (g - 1.0) / (g + 1.0)
            return rho_k * (ratio + gm) / (gm * ratio + 1.0)
        return rho_k * ratio ** (1.0 / g)

    # ------------------------------------------------------------- wave speeds
    def _wave_speeds(self, side):
        """(head, tail, shock) speeds of the left (side=-1) or right (side=+1) wave.

        Shock speeds S_L, S_R: Toro eqs. (4.52), (4.59); rarefaction head/tail
        speeds S_HL, S_TL, S_HR, S_TR: eqs. (4.55), (4.62).  For a shock the
        head and tail speeds both equal the shock speed and shock is not None.
        """
        g = self.gamma
        state, a = (self.left, self._a_left) if side < 0 else (self.right, self._a_right)
        _, u_k, p_k = state
        if self.p_star > p_k:
            s = u_k + side * a * np.sqrt((g + 1.0) / (2.0 * g) * self.p_star / p_k
                                         + (g - 1.0) / (2.0 * g))
            return s, s, s
        a_star = a * (self.p_star / p_k) ** ((g - 1.0) / (2.0 * g))   # eqs. 4.54, 4.61
        return u_k + side * a, self.u_star + side * a_star, None

    def wave_positions(self, t):
        """Positions at time t of the wave fronts (Toro 2009, figs. 4.2 and 4.14).

        Returns a dict with keys ``left_head``, ``left_tail``, ``contact``,
        ``right_tail``, ``right_head`` (a shock has head == tail == shock
        position) and ``left_shock_speed`` / ``right_shock_speed`` (None when
        that wave is a rarefaction).
        """
        lh, lt, ls = self._wave_speeds(-1)
        rh, rt, rs = self._wave_speeds(+1)
        return {
            "left_head": self.x0 + lh * t, "left_tail": self.x0 + lt * t,
            "contact": self.x0 + self.u_star * t,
            "right_tail": self.x0 + rt * t, "right_head": self.x0 + rh * t,
            "left_shock_speed": ls, "right_shock_speed": rs,
        }

    # ---------------------------------------------------------------- sampling
    def sample(self, x, t):
        """Exact solution (rho, v, p) at positions x and time t (Toro section 4.5).

        The solution depends on s = (x - x0)/t only.  Inside a left fan
        (Toro eq. 4.56) and a right fan (eq. 4.63) the isentropic
        self-similar profile is used.  At t == 0 the initial step is returned,
        with x <= x0 taking the left state.
        """
        x = np.asarray(x, dtype=float)
        if t < 0.0:
            raise ValueError("t must be non-negative")
        if t == 0.0:
            is_left = x <= self.x0
            return tuple(np.where(is_left, l, r) for l, r in zip(self.left, self.right))
        s = (x - self.x0) / t
        rho, v, p = (np.empty_like(s) for _ in range(3))
        star_l = (self.rho_star_left, self.u_star, self.p_star)
        star_r = (self.rho_star_right, self.u_star, self.p_star)
        for side, state, star, a in ((-1, self.left, star_l, self._a_left),
                                     (+1, self.right, star_r, self._a_right)):
            on_side = s <= self.u_star if side < 0 else s > self.u_star
            head, tail, _ = self._wave_speeds(side)
            # inner: between the head and the contact; star: between tail and contact.
            inner = on_side & (side * s < side * head)
            star_region = inner & (side * s <= side * tail)
            fan = inner & ~star_region
            for out, k in ((rho, 0), (v, 1), (p, 2)):
                out[on_side] = state[k]
                out[star_region] = star[k]
            rho[fan], v[fan], p[fan] = self._fan(s[fan], state, a, side)
        return rho, v, p

    def _fan(self, s, state, a, side):
        """Isentropic rarefaction fan (Toro eq. 4.56 for side=-1, eq. 4.63 for side=+1)."""
        g = self.gamma
        rho_k, u_k, p_k = state
        c = 2.0 / (g + 1.0) - side * (g - 1.0) / ((g + 1.0) * a) * (u_k - s)
        rho = rho_k * c ** (2.0 / (g - 1.0))
        v = 2.0 / (g + 1.0) * (-side * a + 0.5 * (g - 1.0) * u_k + s)
        p = p_k * c ** (2.0 * g / (g - 1.0))
        return rho, v, p

    def internal_energy(self, rho, p):
        """Specific internal energy u = p / ((gamma - 1) rho) with this solver's gamma."""
        return internal_energy(rho, p, self.gamma)


def sample(left, right, gamma, x, t, x0=0.0):
    """Convenience wrapper: ``ExactRiemann(left, right, gamma, x0).sample(x, t)``."""
    return ExactRiemann(left, right, gamma=gamma, x0=x0).sample(x, t)
