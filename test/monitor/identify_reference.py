"""The in-flight identification's estimator as it was before it was made faster (pitchstab_ros
at b11f50f: identify.py's Identifier, identify_fit.py's fourier_fit and difference_gain_of,
identify_signal.py's SignalSums), kept as the reference of test_identify_fast.py; changed
since only where the package's arithmetic changed (marked "after b11f50f": the phase between
updates by arc_phase, the window's rise from the phase since the start, the noise floor of
the bound, the factors exponential between updates). The constants and the functions that
were not changed are imported from the package."""

from __future__ import annotations

import math

import numpy as np

from pitchstab_ros.monitor.identify import (
    _CADENCE_MAX,
    _COV_RATE,
    _GAP_CYCLES,
    _JUMP,
    _LAG_WIDTHS,
    _MISFIT_FLOOR,
    _MISFIT_RATE,
    _NOISE_D3,
    _TWO_PI,
    _W2_TERMS,
    _ZETA_SHAPE,
    NOT_IDENTIFIED,
    Identification,
    known,
)
from pitchstab_ros.monitor.identify_block import CROSSOVER as _CROSSOVER
from pitchstab_ros.monitor.identify_block import KICK as _KICK
from pitchstab_ros.monitor.identify_fit import (
    _COND_MAX,
    _RAMP_TERMS,
    KAPPA,
    arc_phase,
    band_excitation,
    correlation_of,
    tustin_low_pass,
)
from pitchstab_ros.monitor.identify_fit import RAMP as _RAMP
from pitchstab_ros.monitor.identify_signal import (
    factor_slopes,
    factors_along,
    ratio_of,
    tick_coefficients,
)
from pitchstab_ros.physics import kernels as K  # noqa: N812


def fourier_fit(
    phi: np.ndarray,
    y: np.ndarray,
    corr: np.ndarray,
    taper: np.ndarray | None = None,
    n_real: float | None = None,
    noise_gram: np.ndarray | None = None,
    noise_floor: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Least squares of the complex equations ``y`` ≈ ``phi`` θ (nκ, nκ × p; θ real) with the
    residual correlation ``corr`` (nκ × nκ): (θ, its covariance (module doc), the condition
    number of the column-scaled normal matrix), or None when singular. ``noise_gram`` (p × p):
    the expected Re(NᴴN) of the noise N in the columns, taken out of the normal matrix (the
    bias-compensated least squares of errors in the variables: a noisy column's own noise
    power would shrink its coefficient by the noise's share of it). ``noise_floor``: the least
    residual power per equation the bound takes (added after b11f50f, as in the package)."""
    ph = phi.conj().T
    G = (ph @ phi).real
    if noise_gram is not None:
        G = G - noise_gram
    scale = np.sqrt(np.diag(G))
    if not np.all(scale > 0.0):
        return None
    Gs = G / np.outer(scale, scale)
    try:
        Gs_inv = np.linalg.inv(Gs)
    except np.linalg.LinAlgError:
        return None
    cond = float(np.abs(Gs).sum(axis=0).max() * np.abs(Gs_inv).sum(axis=0).max())
    if not cond < _COND_MAX:
        return None
    Ginv = Gs_inv / np.outer(scale, scale)
    theta = Ginv @ (ph @ y).real
    v = y - phi @ theta
    B = (ph @ (corr @ phi)).real
    GB = Ginv @ B
    dof = float(np.trace(corr).real) - 0.5 * float(np.trace(GB))
    if not dof > 0.0:
        return None
    s2 = max(float(v.real @ v.real + v.imag @ v.imag) / dof, noise_floor)
    cov = 0.5 * s2 * (GB @ Ginv)
    if taper is not None:  # the residuals' own correlation over neighbouring κ (Bartlett)
        Z = np.empty((2 * y.size, phi.shape[1]))
        Z[0::2], Z[1::2] = phi.real, phi.imag
        r = np.empty(2 * y.size)
        r[0::2], r[1::2] = v.real, v.imag
        p = phi.shape[1]
        small = n_real / (n_real - p) if n_real is not None and n_real > p + 1.0 else y.size / dof
        R = np.multiply.outer(r, r) * taper * small
        cov_e = Ginv @ (Z.T @ R @ Z) @ Ginv
        d = np.maximum(np.diag(cov), np.diag(cov_e))
        cov = cov_e
        cov[np.diag_indices_from(cov)] = d
    return theta, cov, cond


def difference_gain_of(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse gains of the central first and second differences on a test function
    e^(st) (the transforms' exponentials, :func:`window` times e^(−iκφ)) at ``z`` = s h
    (complex; h the sample step, s). Summed by parts, Σ e^(st_i)(x_(i+1) − x_(i−1))/(2h)·h
    = −Σ x_i e^(st_i) sinh z while the exact ∫e^(st)ẋ dt = −z Σ x_i e^(st_i): the inverse gains
    are z/sinh z and (z/2)²/sinh²(z/2) (for s = −iω those of :func:`difference_gain`; the
    window's decaying terms, rates up to 3 per radian of phase, need their own)."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-8
    zs = np.where(small, 1.0, z)
    g1 = np.where(small, 1.0, zs / np.sinh(zs))
    s2 = np.sinh(0.5 * zs)
    g2 = np.where(small, 1.0, (0.5 * zs) ** 2 / (s2 * s2))
    return g1, g2


class ReferenceSignalSums:
    """One measured signal's carried samples (the last three stamps and values, for the
    differences across ticks) and its transform sums."""

    __slots__ = ("S", "restarted", "start", "t", "x")

    def __init__(self, channels: int) -> None:
        self.t = np.empty(0)
        self.x = np.empty(0)
        self.S = np.zeros((channels, KAPPA.size * _RAMP_TERMS.size), dtype=complex)
        self.start = 0.0  # the first stamp of a run (after a gap), s ...
        self.restarted = False  # ... just set

    def take(
        self, t: np.ndarray, x: np.ndarray, tk: float, gap: float, keep: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The carried and new samples up to ``tk`` (s) after the last gap longer than ``gap``
        (s), or None when fewer than ``keep`` + 1; the last ``keep`` are carried on."""
        last = self.t[-1] if self.t.size else -math.inf
        lo = int(np.searchsorted(t, last, side="right"))
        hi = int(np.searchsorted(t, tk, side="right"))
        if hi <= lo:
            return None
        tt = np.concatenate((self.t, t[lo:hi]))
        xx = np.concatenate((self.x, x[lo:hi]))
        if not self.t.size:
            self.start, self.restarted = float(tt[0]), True
        dt = np.diff(tt)
        if dt.size and float(dt.max()) > gap:
            i = int(np.flatnonzero(dt > gap)[-1]) + 1
            tt, xx = tt[i:], xx[i:]
            self.start, self.restarted = float(tt[0]), True
        self.t, self.x = tt[-keep:], xx[-keep:]
        if tt.size <= keep:
            return None
        return tt, xx

    def clear(self) -> None:
        self.t = np.empty(0)
        self.x = np.empty(0)
        self.S[:] = 0.0
        self.start, self.restarted = 0.0, False


class ReferenceIdentifier:
    """The online estimator (module doc): feed it the α (and q) samples and the filtered state
    at each tick; it keeps the recursive transform sums, weighted by their age in pitch cycles."""

    def __init__(self, forgetting_factor: float = 0.8, min_excitation: float = 4.0) -> None:
        self.forgetting_factor = float(forgetting_factor)
        self.min_excitation = float(min_excitation)
        self._f = math.nan
        self.clear()

    def clear(self) -> None:
        """Forget everything (a reset)."""
        self._start: float | None = None  # the data's start (s): the window rises from it
        self._h = [0.0, 0.0]  # the sample steps of α and q, s
        self._misfit: float | None = None  # the running mean of the fit's relative misfit ...
        self._misfit_n = 0  # ... over this many updates so far
        self._cov: np.ndarray | None = None  # the running mean of the covariance
        self._alpha = ReferenceSignalSums(10)
        self._af = np.empty(0)  # the fused α of the carried samples, rad
        self._af_t = -math.inf  # the stamp of the last fused one, s
        self._af_in = (0.0, 0.0)  # q (rad/s) and α (rad) there
        self._q = ReferenceSignalSums(2)
        self._w2 = np.zeros(_W2_TERMS.size)  # Σ (k₁w)² e^(ψ(2β + m)): the stiffness's noise
        self._noise = np.zeros(2)  # Σw (Δ³α)², Σw
        self._q_noise = np.zeros(2)  # Σw (Δ³q)², Σw
        self._q_d2 = np.zeros(2)  # Σw (Δ²q)², Σw: the kick detector's scale
        self._cycles = 0.0
        self._tick_t: float | None = None  # the last update's tick, s
        self._last_tick: float | None = None  # the last tick, s
        self._phase = 0.0  # the file's phase at the last tick, rad ...
        self._phase_done = 0.0  # ... and at the last update
        self._pending = 0  # ticks since the last update
        self._tick_dt = 0.0  # the last tick interval, s
        self._coef: np.ndarray | None = None
        self._omega = _TWO_PI
        # (after b11f50f, as in the package: the phase between updates by arc_phase)
        self._omega_done = _TWO_PI  # the file's √c at the last update, rad/s
        self._arc = (0.0, 0.0, _TWO_PI, _TWO_PI, _TWO_PI)  # this update's phase arc
        self._start_phase = 0.0  # the file's phase at the data's start, rad
        self.latest = NOT_IDENTIFIED

    def _forgetting(self) -> None:
        f = self.forgetting_factor
        if f != self._f:
            self._f = f
            self._beta = -math.log(f) / _TWO_PI  # forgetting rate per radian of phase
            # exp(ψ s): the weight's exponentials and the test function at phase ψ (κ-major)
            rates = self._beta + _RAMP * np.arange(_RAMP_TERMS.size)
            self._s = (rates[None, :] - 1j * KAPPA[:, None]).ravel()
            self._rates, self._minus_i_kappa = rates, -1j * KAPPA
            self._rates2 = 2.0 * self._beta + _RAMP * np.arange(_W2_TERMS.size)  # of the window²
            self._bands: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}

    def _band(self, cycles: float) -> tuple[np.ndarray, np.ndarray, float]:
        """The transforms' correlation over κ (:func:`correlation_of`), the Bartlett taper of
        the residuals' (real and imaginary rows) and the number of independent real equations,
        for the memory's effective forgetting rate: β, or 1/(2π cycles) while fewer cycles
        than the forgetting's 1/(2πβ) are in it."""
        step = float(KAPPA[1] - KAPPA[0])
        beta = max(self._beta, 1.0 / (_TWO_PI * max(cycles, 1e-9)))
        lag = min(KAPPA.size - 1, max(1, math.ceil(_LAG_WIDTHS * beta / step)))
        got = self._bands.get(lag)
        if got is None:
            k = np.arange(2 * KAPPA.size) // 2  # the real and imaginary rows of each κ
            k = np.abs(np.subtract.outer(k, k))
            beta_lag = lag * step / _LAG_WIDTHS
            # independent real equations: the band over the transforms' noise bandwidth 2πβ
            n_real = 2.0 * float(KAPPA[-1] - KAPPA[0] + step) / (_TWO_PI * beta_lag)
            taper = np.maximum(0.0, 1.0 - k / (lag + 1.0))
            got = (correlation_of(KAPPA, beta_lag), taper, n_real)
            self._bands[lag] = got
        return got

    def update(
        self,
        t: np.ndarray,
        x: np.ndarray,
        tk: float,
        state: tuple[float, ...],
        vk: K.VehicleConstants,
        omega: float,
        q: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Identification:
        """Take the α samples ``t``, ``x`` (s, rad; sorted stamps) up to the tick ``tk`` (s) and
        those of q, ``q`` = (stamps s, rad/s) when measured; ``state`` = (V, V̇, V̈, ρ, l₁, l₂,
        T, Ṫ, T̈) at ``tk`` (SI, l₁ = d ln ρ/dt, l₂ = ½ d² ln ρ/dt²); ``omega`` the vehicle
        file's √c now (rad/s; NaN or <= 0: the last one). Returns (and keeps in :attr:`latest`)
        this tick's identification."""
        self._forgetting()
        if omega > 0.0 and math.isfinite(omega):
            self._omega = omega
        if self._last_tick is not None and tk > self._last_tick:
            self._tick_dt = tk - self._last_tick
            self._phase += self._omega * self._tick_dt  # the file's phase, rad
        self._last_tick = tk
        self._pending += 1
        t_prev = self._tick_t
        if t_prev is not None and self._pending < self._cadence():
            return self.latest  # the estimate is refreshed every quarter cycle (module doc)
        self._pending = 0
        coef = tick_coefficients(vk, state)
        prev = self._coef if self._coef is not None and t_prev is not None else coef
        if t_prev is not None and tk > t_prev:
            dphi = self._phase - self._phase_done
            om = dphi / (tk - t_prev)  # the mean rate of the phase since the last update
            rot = np.exp(-dphi * self._s)  # age the sums by Δφ, relative to the new tick
            self._alpha.S *= rot
            self._q.S *= rot
            decay = math.exp(-self._beta * dphi)
            self._w2 *= np.exp(-dphi * self._rates2)
            self._noise *= decay
            self._q_noise *= decay
            self._q_d2 *= decay
            self._cycles = self._cycles * decay + dphi / _TWO_PI
            span = tk - t_prev
            self._arc = (span, dphi, self._omega_done, self._omega, om)
        else:
            om, span = self._omega, 0.0
            self._arc = (0.0, 0.0, om, om, om)
        self._tick_t, self._coef, self._phase_done = tk, coef, self._phase
        self._omega_done = self._omega
        slope = factor_slopes(coef, prev, span)  # (after b11f50f, as in the package)
        gap = _GAP_CYCLES * _TWO_PI / self._omega
        drop = None
        if q is not None:
            drop = self._add_q(q[0], q[1], tk, om, gap, coef, slope)
        self._add_alpha(t, x, tk, om, gap, coef, slope, q, drop)
        self.latest = self._estimate(vk, q is not None)
        return self.latest

    def _cadence(self) -> int:
        """Ticks between the estimator's updates: a quarter of the file's pitch period at the
        tick rate, 1 to :data:`_CADENCE_MAX`."""
        per_tick = self._omega * self._tick_dt  # rad of phase per tick
        if not per_tick > 0.0:
            return 1
        return max(1, min(_CADENCE_MAX, int(0.5 * math.pi / per_tick)))

    def _restart(self, sig: ReferenceSignalSums) -> None:
        """When a signal (re)started (its first samples, or after a gap): both sums start again
        from its first stamp, so that every term of an equation covers the same stamps."""
        if sig.restarted:
            sig.restarted = False
            if self._start is None or sig.start > self._start:
                if self._start is not None:
                    self._alpha.S[:] = 0.0
                    self._w2[:] = 0.0
                    self._q.S[:] = 0.0
                    self._cov = None
                self._start = sig.start
                psi = arc_phase(np.array([sig.start]), float(self._tick_t), self._arc)
                self._start_phase = self._phase + float(psi[0])

    def _weights(
        self, tt: np.ndarray, span: np.ndarray, tk: float, om: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The test functions times the forgetting, the trapezoid weights and the rise of the
        window from the start of the data (:func:`window`'s ramp the other way), n × nκ, and
        the trapezoid weights times that rise (s), n."""
        psi = arc_phase(tt, tk, self._arc)  # phase relative to the tick, rad (<= 0)
        w = 0.5 * span
        u = (psi + (self._phase - self._start_phase)) * _RAMP  # the phase since the start
        if u.size and float(u[0]) < 40.0:
            w = w * (1.0 - np.exp(-np.maximum(u, 0.0))) ** 3
        # exp(ψ(β_j − iκ)) as exp(−iκψ)·(exp(β_jψ)·w): one complex exponential per κ
        E = np.exp(np.multiply.outer(psi, self._minus_i_kappa))
        R = np.exp(np.multiply.outer(psi, self._rates)) * w[:, None]
        return (E[:, :, None] * R[:, None, :]).reshape(psi.size, -1), w

    def _gains(self, om: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The inverse gains of the central first and second differences on each of the sums'
        exponentials e^(ψs) (ψ = om (t − tk), the window's four terms times e^(−iκψ)), sample
        step ``h`` (s) and phase rate ``om`` (rad/s) of this update (:func:`difference_gain_of`):
        the sums of the differenced terms are multiplied by them as they are added."""
        return difference_gain_of(self._s * (om * h))

    def _fused(self, T, A, q, a, om) -> np.ndarray:
        """α through the complementary filter α̇_f = q − aα_f + ω_c(α − α_f) (the kinematics
        of Eq 2 with the measured q; ω_c = :data:`_CROSSOVER` √c_file) at the stamps ``T`` of
        the α samples ``A``: in the band of the pitch oscillation it is the integrated gyro, the
        vane's noise reduced by ω_c/ω (module doc). Gravity's g cos γ/V is left out: it only
        offsets α_f by a slowly varying trim (the trim moment's column takes it). Tustin's rule
        prewarped at the file's frequency (:func:`.identify_fit.tustin_low_pass`)."""
        carried = int(np.searchsorted(T, self._af_t, side="right"))
        old = self._af[self._af.size - carried :] if carried else self._af[:0]
        Tn, An = T[carried:], A[carried:]
        if Tn.size == 0:
            return old
        qn = np.interp(Tn, q[0], q[1])
        wc = _CROSSOVER * om
        if carried:
            t0, x0, (q0, a0) = T[carried - 1], float(old[-1]), self._af_in
        else:
            t0, x0, q0, a0 = float(Tn[0]), float(An[0]), float(qn[0]), float(An[0])
        inp = qn + wc * An
        prev_inp = np.concatenate(([q0 + wc * a0], inp[:-1]))
        dt = np.diff(np.concatenate(([t0], Tn)))
        xf = tustin_low_pass(x0, inp, prev_inp, dt, a + wc, om)
        Af = np.concatenate((old, xf))
        self._af, self._af_t, self._af_in = Af[-3:], float(T[-1]), (float(qn[-1]), float(An[-1]))
        return Af

    def _add_alpha(self, t, x, tk, om, gap, coef, slope, q, drop) -> None:
        got = self._alpha.take(t, x, tk, gap, 3)
        self._restart(self._alpha)
        if got is None:
            return
        T, A = got  # the samples i = 2 .. n-2 are this tick's (centred differences)
        span = T[3:] - T[1:-2]
        wspan = span  # the trapezoid weights (times 2)
        if drop is not None:  # the stamps of a kick in q: left out of every term
            wspan = np.where((T[2:-1] >= drop[0]) & (T[2:-1] <= drop[1]), 0.0, span)
        s = np.diff(A[1:]) / np.diff(T[1:])
        self._h[0] = 0.5 * float(span.mean())  # the sample step, s
        a = A[2:-1]
        ad = (A[3:] - A[1:-2]) / span
        add = 2.0 * (s[1:] - s[:-1]) / span
        tt = T[2:-1]
        Kc = factors_along(coef, slope, tt - tk, np.empty((6, tt.size)))  # along the stamps
        b0, c0, k1, g, cq, ga = Kc
        X = np.empty((10, a.size))
        # Eq 4 at D = C_mα = 0 is X0 + X7 + X8; the differences' terms apart (their gain in
        # the band is corrected at the fit, see _estimate)
        X[0] = add
        X[7] = b0 * ad
        X[8] = c0 * a
        X[1] = k1 * a  # Eq 6, (V/L)²μσ(−C_mα)
        X[2] = g * ad  # Eq 5, −(V/L)μσD ...
        X[9] = cq * a  # ... and Eq 6, C_mq
        X[3] = 1.0  # trim
        af = a
        if q is not None and q[0].size:
            af = self._fused(T, A, q, float(coef[0]), om)[2:-1]
        X[4] = ga * af  # the moment equation's C_mα̇ γ̇ (times −(1 − r))
        X[5] = k1  # trim moment C_m0
        X[6] = k1 * af  # the moment equation's stiffness, Eq 3
        W, w = self._weights(tt, wspan, tk, om)
        XW = X @ W
        g1, g2 = self._gains(om, self._h[0])  # the differences' gains in the band, exact
        XW[0] *= g2
        XW[2] *= g1
        XW[7] *= g1
        self._alpha.S += XW
        kw = k1 * w
        psi = arc_phase(tt, tk, self._arc)
        self._w2 += (kw * kw) @ np.exp(np.multiply.outer(psi, self._rates2))
        d3 = np.diff(A, 3)
        wn = np.exp(self._beta * (T[3:] - tk) * om)
        self._noise += (wn @ (d3 * d3), wn.sum())

    def _add_q(self, t, x, tk, om, gap, coef, slope) -> tuple[float, float] | None:
        """Add the q samples to the sums of the moment equation; returns the stamps (s) around
        a kick left out (None when none): a step of q (an impulsive moment, Eq 3 does not hold
        across it) is a second difference of q beyond :data:`_KICK` RMS of the past ones."""
        got = self._q.take(t, x, tk, gap, 3)
        self._restart(self._q)
        if got is None:
            return None
        T, Q = got  # the samples i = 2 .. n-2 are this tick's
        span = T[3:] - T[1:-2]
        tt = T[2:-1]
        d2 = Q[2:] - 2.0 * Q[1:-1] + Q[:-2]  # centred at 1 .. n-2
        sq, sw = self._q_d2
        drop = None
        wspan = span
        if sw > 0.0:
            big = np.zeros(T.size, dtype=bool)
            big[1:-1] = np.abs(d2) > _KICK * math.sqrt(sq / sw)
            near = big[1:-2] | big[2:-1] | big[3:]  # a point whose difference spans the step
            if near.any():
                wspan = np.where(near, 0.0, span)
                hit = tt[near]
                h = float(span.max())
                drop = (float(hit[0]) - 0.25 * h, float(hit[-1]) + 0.25 * h)
                d2 = d2[~big[1:-1]]
        wd = np.exp(self._beta * (T[-d2.size :] - tk) * om) if d2.size else d2
        self._q_d2 += (wd @ (d2 * d2), wd.sum())
        g = factors_along(
            coef[3:4], (slope[0][3:4], slope[1][3:4]), tt - tk, np.empty((1, tt.size))
        )[0]
        X = np.empty((2, tt.size))
        X[0] = (Q[3:] - Q[1:-2]) / span  # q̇, Eq 3
        self._h[1] = 0.5 * float(span.mean())
        X[1] = g * Q[2:-1]  # hσρV q
        XW = X @ self._weights(tt, wspan, tk, om)[0]
        XW[0] *= self._gains(om, self._h[1])[0]
        self._q.S += XW
        d3 = np.diff(Q, 3)
        wn = np.exp(self._beta * (T[3:] - tk) * om)
        self._q_noise += (wn @ (d3 * d3), wn.sum())
        return drop

    def _noise_shape(self, vk: K.VehicleConstants, with_q: bool, noise: float) -> np.ndarray:
        """How the equation error's noise scales over κ (the equations are divided by it):
        α noise n through Eq 4, |c − ω² + ibω|·n at ω = κ√c_file with the latest identified
        (else the file's) c and a damping ratio of :data:`_ZETA_SHAPE`; with q, α noise through
        the stiffness and gyro noise n_q through q̇, c·n + iω n_q. Complex, so that the
        divided equations' noise has the correlation of :func:`correlation_of` (module doc)."""
        om = self._omega * KAPPA
        c = self._omega * self._omega
        last = self.latest
        if last.identifiable and vk.Cm_alpha != 0.0 and last.Cm_alpha / vk.Cm_alpha > 0.0:
            c *= last.Cm_alpha / vk.Cm_alpha
        if with_q:
            sq, snq = self._q_noise
            nq = math.sqrt(sq / snq / _NOISE_D3) if snq > 0.0 else 0.0
            lam = c * noise + 1j * om * nq
        else:
            lam = c - om * om + 2j * _ZETA_SHAPE * self._omega * om
        top = float(np.abs(lam).max())
        if not top > 0.0:
            return np.ones(KAPPA.size, dtype=complex)
        return np.where(np.abs(lam) < 1e-3 * top, 1e-3 * top, lam)

    def _jumped(self, y: np.ndarray, fitted: np.ndarray, n_real: float, p: int) -> bool:
        """Whether the fit's relative misfit |y − Φθ|²/|y|² per residual degree of freedom (times
        n/(n − p), n = ``n_real`` independent real equations, p parameters, as the covariance's)
        jumped beyond :data:`_JUMP` times its running mean and :data:`_MISFIT_FLOOR` (an impulse
        the equation does not hold across, e.g. a pitch kick seen in α alone): then every sum
        starts again from now (the window rises from here) and True. With n <= p + 1 (the first
        cycle or so: the fit all but interpolates the transforms, and a misfit of 2e-5 there
        made the next update's 3e-4 a jump) the misfit is neither tested nor averaged; the mean
        is the plain one of its first 1/:data:`_MISFIT_RATE` updates (not the first alone)."""
        if not n_real > p + 1.0:
            return False
        v = y - fitted
        mis = float(np.vdot(v, v).real) / max(float(np.vdot(y, y).real), 1e-300)
        mis *= n_real / (n_real - p)
        typ = self._misfit
        if typ is not None and mis > _JUMP * typ and mis > _MISFIT_FLOOR:
            self._alpha.S[:] = 0.0
            self._q.S[:] = 0.0
            self._w2[:] = 0.0
            self._start, self._cycles, self._misfit, self._cov = self._tick_t, 0.0, None, None
            self._start_phase = self._phase  # (after b11f50f, as in the package)
            self._misfit_n = 0
            return True
        self._misfit_n += 1
        rate = max(_MISFIT_RATE, 1.0 / self._misfit_n)
        self._misfit = mis if typ is None else typ + rate * (mis - typ)
        return False

    def _excitation(
        self, S_k: np.ndarray, S_trim: np.ndarray, noise: float, with_q: bool
    ) -> tuple[float, float]:
        """(excitation, the expected noise power Σ_κ E|N(κ)|² of the stiffness column): the RMS
        of the oscillation of α in the band of the transforms over the memory, weighted as the
        stiffness column weights it (k₁ = (hσ/L)ρV² along the samples), the trim and the
        noise's own share taken out, divided by the per-sample noise std of the α the
        regressors use there (module doc). From the stiffness column's transforms ``S_k``
        (k₁α, or k₁α_f with q) less their least-squares multiple of the trim moment's
        ``S_trim`` (k₁: the window's leak of the mean into the band), Parseval over the κ grid:
        :func:`.identify_fit.band_excitation`, Q = Σ(k₁w)²Δt² (the noise power of a transform
        per unit variance), σ_κ the noise std of that α at κω: σ_n alone; with q the fused α's,
        √(ω_c²σ_n² + σ_q²)/|a + ω_c + iκω| (the complementary filter's response)."""
        Q = float(_W2_TERMS @ self._w2)
        if not Q > 0.0:
            return 0.0, 0.0
        om = self._omega
        if with_q:
            sq, snq = self._q_noise
            nq2 = sq / snq / _NOISE_D3 if snq > 0.0 else 0.0
            wc = _CROSSOVER * om
            k = (float(self._coef[0]) if self._coef is not None else 0.0) + wc
            var = (wc * wc * noise * noise + nq2) / (k * k + (KAPPA * om) ** 2)
            var1 = (wc * wc * noise * noise + nq2) / (k * k + om * om)
        else:
            var = np.full(KAPPA.size, noise * noise)
            var1 = noise * noise
        band = om * float(KAPPA[1] - KAPPA[0]) * self._h[0] / math.pi
        return band_excitation(S_k, S_trim, Q, var, var1, band)

    def _estimate(self, vk: K.VehicleConstants, with_q: bool) -> Identification:
        sn, snw = self._noise
        if not snw > 0.0:
            return NOT_IDENTIFIED
        noise = math.sqrt(sn / snw / _NOISE_D3)
        S = self._alpha.S.reshape(-1, KAPPA.size, _RAMP_TERMS.size) @ _RAMP_TERMS
        excitation, n_power = self._excitation(S[6] if with_q else S[1], S[5], noise, with_q)
        cycles = self._cycles
        base = Identification(
            excitation=excitation, cycles=cycles, alpha_noise_std=noise, pitch_rate=with_q
        )
        if not (excitation >= self.min_excitation and cycles >= 1.0):
            return base
        if with_q:
            Sq = self._q.S.reshape(-1, KAPPA.size, _RAMP_TERMS.size) @ _RAMP_TERMS
            r = ratio_of(vk)
            phi = np.column_stack((S[6], Sq[1] - (1.0 - r) * S[4], S[5]))
            y = Sq[0]
        else:
            phi = np.column_stack((S[1], S[2] + S[9], S[3]))
            y = S[0] + S[7] + S[8]
        lam = self._noise_shape(vk, with_q, noise)
        rms2 = float(np.mean(lam.real**2 + lam.imag**2))
        lam /= math.sqrt(rms2)
        corr, taper, n_real = self._band(cycles)
        gram = None
        if with_q:  # the fused α's noise in the stiffness column (errors in the variables)
            gram = np.zeros((3, 3))
            gram[0, 0] = n_power
        floor = 0.0  # (after b11f50f, as in the package: the α noise's own equation error)
        k1 = float(self._coef[2]) if self._coef is not None else 0.0
        if not with_q and k1 > 0.0:
            floor = noise * noise * float(_W2_TERMS @ self._w2) * rms2 / (k1 * k1)
        shaped = lam[:, None] * corr * lam.conj()[None, :]
        fit = fourier_fit(phi, y, shaped, taper, n_real, gram, floor)
        if fit is None:
            return base
        theta, cov, _cond = fit
        if not with_q and self._jumped(y, phi @ theta, n_real, phi.shape[1]):
            return base
        # without q the sandwich's own scatter from update to update is large (few degrees of
        # freedom; σ moves by 20-34 % per update): its running mean over the last updates (reset
        # with the sums). With q it moves by 5-10 % (the gyro's white noise dominates the
        # equation error) and a mean would only lag the bounds' growth as the oscillation decays
        # into the noise (at half the variance on the slender re-entry's last second)
        if not with_q:
            prev = self._cov
            self._cov = cov = cov if prev is None else prev + _COV_RATE * (cov - prev)
        sa, sd = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
        converged = all(known(vk, float(theta[0]), sa, sd))
        return Identification(
            Cm_alpha=float(theta[0]),
            Cm_damping=float(theta[1]),
            sigma_Cm_alpha=sa,
            sigma_Cm_damping=sd,
            excitation=excitation,
            converged=converged,
            identifiable=True,
            cycles=cycles,
            alpha_noise_std=noise,
            covariance=(float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])),
            pitch_rate=with_q,
        )
