"""In-flight identification of the pitch dynamics: C_mα and C_mq + C_mα̇ from the measured α (and q).

The equations are stated in docs/equations.md, "In-flight identification"; in short:

Equation error
    Without q, Eq 4 with b, c of Eqs 5, 6 is linear in θ = (C_mα, D = C_mq + C_mα̇) once the
    C_mq that Eq 6 carries alone is written r·D, r = C_mq/(C_mq + C_mα̇) of the vehicle file (1
    when that sum is 0): α̈ + b₀α̇ + c₀α = φ₁ C_mα + φ₂ D + θ₀, with b₀, c₀ Eqs 5, 6 at
    D = C_mα = 0, φ₁ = (hσ/L)ρV²α, φ₂ = hσρVα̇ + r(h²σC_Lα ρ²V² + hσρT/m)α, h = S/(2m), θ₀ a
    nuisance (the trim that gravity gives α). With the measured pitch rate q, the moment
    equation (Eq 3) itself: q̇ = (hσ/L)ρV² (C_mα α_f + C_m0) + hσρV D (q − (1 − r) a α_f),
    a = A₄ρV + T/(mV) (γ̇ = aα, §2), C_m0 a nuisance trim moment, α_f the measured α through a
    complementary filter with the integrated q (:meth:`Identifier._fused`; Tustin's rule
    prewarped at the file's pitch frequency).

Recursive Fourier-transform regression (Morelli, AIAA-99-4043)
    Each term of the equation, sampled on its own signal's stamps (derivatives by central
    differences, their gain on each of the sums' exponentials undone as the samples are added,
    :func:`.identify_fit.difference_gain_of`; the equation's factors exponential between the
    updates where they keep their sign, :func:`.identify_signal.factor_slopes`), is
    transformed with the test functions exp(−iκφ) at :data:`KAPPA` multiples κ of
    the vehicle file's pitch phase φ = ∫√c dt (a chirp that follows the file's frequency along
    the flight; between updates the cubic that matches φ and √c at both ends,
    :func:`.identify_fit.arc_phase`, so that the phase and its rate have no kink), weighted by
    the window of :func:`.identify_fit.window`: forgetting f^(age in
    cycles), f = ``identification.forgetting_factor``, rising smoothly from now and from the
    start of the data. The window is a sum of four exponentials, so the sums are recursive: at
    each update the stored ones are rotated and decayed by the phase since the last update and
    the new samples added, a cost that does not grow with the memory. The estimator is updated
    every quarter of the file's pitch period (1 to :data:`_CADENCE_MAX` ticks); the ticks between
    keep its latest estimate.

Bounds (coloured residuals; Grauer & Morelli, NASA NTRS 20160007740)
    The sandwich G⁻¹BG⁻¹ of :func:`.identify_fit.fourier_fit`: the transforms' correlation over κ
    (:func:`.identify_fit.correlation_of`) times the equation error's spectrum, or, where
    larger, the residuals' own products over neighbouring κ (Bartlett), averaged over the last
    updates without q (with q it is steady enough as it is). Without q the equation error's
    power is at least that of the α noise through Eq 4: E|v(κ)|² = σ_n² Q |λ(κ)|²/k₁², Q =
    Σ(k₁w)²Δt² and λ the noise shape (:meth:`Identifier._noise_shape`, k₁ = (hσ/L)ρV² now;
    the shape scales with k₁ along the memory); the residuals' estimate is floored there (with
    fewer independent equations than about 2p, in the first cycles, it falls below it by
    chance; past 4 cycles of the re-entry probe their median ratio is 1.0). With q the normal
    matrix G has the fused α's expected noise power in the stiffness column taken out (errors
    in the variables; :meth:`Identifier._excitation`).

Impulses
    A step of q (a pitch kick) is left out of every term (:data:`.identify_block.KICK`); without
    q, a jump of the fit's misfit per residual degree of freedom (:data:`_JUMP`,
    :meth:`Identifier._jumped`) starts the sums again.

Identifiability (``identification.min_excitation``)
    The excitation is the RMS of α's oscillation in the band of the transforms over the memory,
    weighted as the stiffness column weights it (the trim and the noise's own share taken out),
    divided by the per-sample noise of the α that column uses: the α noise σ_n (from the third
    differences of α, var Δ³n = 20σ_n²), with q the fused α's at the pitch frequency. Nothing is
    identified (``identifiable`` false, NaN values) below ``min_excitation``, with less than one
    pitch cycle of data in the memory, or with G ill-conditioned (condition number of the
    column-scaled G above 1e8). ``converged``: identifiable, σ(C_mα) below 5 % of |C_mα| and
    σ·σ(D) below 25 % of max(|C_Lα|, σ|D_file|), the terms of the bracket of Eq 5 it enters
    (D_file: the vehicle file's, so that a wild estimate does not converge by its own size).

Pure: numpy and the physics kernels' vehicle constants, no ROS.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812

from .identify_block import CROSSOVER, BlockSums
from .identify_fit import (
    _RAMP_TERMS,
    KAPPA,
    arc_phase,
    band_excitation,
    correlation_of,
    difference_gain,
    fourier_fit,
    window,
)
from .identify_fit import RAMP as _RAMP
from .identify_signal import SignalSums, factor_slopes, ratio_of, tick_coefficients

__all__ = [
    "IDENTIFICATION_LABELS",
    "KAPPA",
    "Identification",
    "Identifier",
    "correlation_of",
    "difference_gain",
    "fourier_fit",
    "identified_constants",
    "known",
    "window",
]

_NAN = math.nan
_TWO_PI = 2.0 * math.pi
_CADENCE_MAX = 5  # the estimator is updated at least every this many ticks
_GAP_CYCLES = 0.1  # a gap in a signal longer than this fraction of a pitch period restarts it
_CONV_CM_ALPHA = 0.05  # converged: σ(C_mα) below this fraction of |C_mα| ...
_CONV_DAMPING = 0.25  # ... and σ·σ(D) below this fraction of max(|C_Lα|, σ|D|) (Eq 5's bracket)
_NOISE_D3 = 20.0  # var of the third difference of white noise / its variance
_JUMP = 10.0  # a misfit this many times its running mean restarts the sums ...
_MISFIT_RATE = 0.1  # ... a mean over about 10 updates
_COV_RATE = 0.3  # the covariance's running mean over about 3 updates (without q)
_MISFIT_FLOOR = 1e-4  # (a misfit of 1 % of the equation's amplitude at least)
_LAG_WIDTHS = 8.0  # the residuals' correlation is taken over this many forgetting rates of κ
_W2_TERMS = np.array([1.0, -6.0, 15.0, -20.0, 15.0, -6.0, 1.0])  # (1 − x)⁶: the window²
_ZETA_SHAPE = 0.05  # the damping ratio of the noise shape without q (keeps it finite at κ = 1)

# Contract for ground tools: add at the end, never rename or reorder (docs/interface.md).
IDENTIFICATION_LABELS: tuple[str, ...] = (
    "Cm_alpha",
    "Cm_q_plus_Cm_alphadot",
    "sigma_Cm_alpha",
    "sigma_Cm_q_plus_Cm_alphadot",
    "excitation",
    "converged",
    "identifiable",
    "cycles",
    "alpha_noise_std",
    "model_mismatch",
    "pitch_rate_used",
    "damping_resolution",
)


class Identification(NamedTuple):
    """The identified derivatives at a tick (per radian, L/V rate convention; NaN where not
    identified), their 1σ bounds, the excitation (α RMS / noise), the flags, the pitch cycles in
    the memory (weighted by their forgetting), the estimated α noise (rad), the covariance and
    whether the moment equation with the measured q was used."""

    Cm_alpha: float = _NAN
    Cm_damping: float = _NAN  # C_mq + C_mα̇
    sigma_Cm_alpha: float = _NAN
    sigma_Cm_damping: float = _NAN
    excitation: float = _NAN
    converged: bool = False
    identifiable: bool = False
    cycles: float = 0.0
    alpha_noise_std: float = _NAN
    covariance: tuple[float, float, float] = (_NAN, _NAN, _NAN)  # var α, cov, var D
    pitch_rate: bool = False

    def vector(self, mismatch: bool = False, resolution: float = _NAN) -> list[float]:
        """Values in :data:`IDENTIFICATION_LABELS` order (flags as 0.0 / 1.0), ``mismatch`` the
        debounced model_mismatch and ``resolution`` the damping_resolution of :mod:`.identified`."""
        return [float(x) for x in self[:9]] + [float(mismatch), float(self.pitch_rate), resolution]


NOT_IDENTIFIED = Identification()


def known(
    vk: K.VehicleConstants, Cm_alpha: float, sigma_Cm_alpha: float, sigma_Cm_damping: float
) -> tuple[bool, bool]:
    """Whether C_mα and C_mq + C_mα̇ are known to their tolerances (module doc: σ(C_mα) <= 5 %
    of |C_mα|; σ·σ(D) <= 25 % of max(|C_Lα|, σ|D_file|))."""
    d_file = abs(vk.Cm_q + vk.Cm_alphadot)
    return (
        sigma_Cm_alpha <= _CONV_CM_ALPHA * abs(Cm_alpha),
        vk.sigma * sigma_Cm_damping <= _CONV_DAMPING * max(abs(vk.CL_alpha), vk.sigma * d_file),
    )


def identified_constants(vk: K.VehicleConstants, ident: Identification) -> K.VehicleConstants:
    """The vehicle file's constants with the identified C_mα and C_mq + C_mα̇ (split as in the
    file, see :func:`ratio_of`)."""
    r = ratio_of(vk)
    return K.VehicleConstants.derive(
        vk.m,
        vk.L,
        vk.S,
        vk.sigma,
        vk.CL_alpha,
        vk.CD,
        ident.Cm_alpha,
        (1.0 - r) * ident.Cm_damping,
        r * ident.Cm_damping,
    )


class Identifier(BlockSums):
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
        # the sums of α's 10 terms and q's 2 in one array (rotated at once, combined in one product)
        self._S = np.zeros((12, KAPPA.size * _RAMP_TERMS.size), dtype=complex)
        self._alpha = SignalSums(10, self._S[:10])
        self._af = np.empty(0)  # the fused α of the carried samples, rad
        self._af_t = -math.inf  # the stamp of the last fused one, s
        self._af_in = (0.0, 0.0)  # q (rad/s) and α (rad) there
        self._q = SignalSums(2, self._S[10:])
        self._columns: tuple | None = None  # (with_q, r, the matrix of _combine)
        self._w2 = np.zeros(_W2_TERMS.size)  # Σ (k₁w)² e^(ψ(2β + m)): the stiffness's noise
        self._noise = (0.0, 0.0)  # Σw (Δ³α)², Σw
        self._q_noise = (0.0, 0.0)  # Σw (Δ³q)², Σw
        self._q_d2 = (0.0, 0.0)  # Σw (Δ²q)², Σw: the kick detector's scale
        self._gain_memo: tuple | None = None  # the last update's difference gains
        self._tt_q: np.ndarray | None = None  # this update's q stamps ...
        self._q_block: tuple | None = None  # ... and q's samples, between α's and q's sums
        self._q_dropped = False  # α's restart cleared the sums after q's were taken
        self._q_noise_only: tuple | None = None  # q's block when its terms went with α's
        self._cycles = 0.0
        self._tick_t: float | None = None  # the last update's tick, s
        self._last_tick: float | None = None  # the last tick, s
        self._phase = 0.0  # the file's phase at the last tick, rad ...
        self._phase_done = 0.0  # ... and at the last update
        self._pending = 0  # ticks since the last update
        self._tick_dt = 0.0  # the last tick interval, s
        self._coef: np.ndarray | None = None
        self._omega = _TWO_PI
        self._omega_done = _TWO_PI  # the file's √c at the last update, rad/s
        self._arc = (0.0, 0.0, _TWO_PI, _TWO_PI, _TWO_PI)  # this update's phase arc (arc_phase)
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
            self._S *= rot
            decay = math.exp(-self._beta * dphi)
            self._w2 *= np.exp(-dphi * self._rates2)
            self._noise = (self._noise[0] * decay, self._noise[1] * decay)
            self._q_noise = (self._q_noise[0] * decay, self._q_noise[1] * decay)
            self._q_d2 = (self._q_d2[0] * decay, self._q_d2[1] * decay)
            self._cycles = self._cycles * decay + dphi / _TWO_PI
            span = tk - t_prev
            self._arc = (span, dphi, self._omega_done, self._omega, om)
        else:
            om, span = self._omega, 0.0
            self._arc = (0.0, 0.0, om, om, om)
        self._tick_t, self._coef, self._phase_done = tk, coef, self._phase
        self._omega_done = self._omega
        slope = factor_slopes(coef, prev, span)
        gap = _GAP_CYCLES * _TWO_PI / self._omega
        drop = None
        self._tt_q = self._q_block = self._q_noise_only = None
        if q is not None:
            drop = self._add_q(q[0], q[1], tk, om, gap, coef, slope)
        E = self._add_alpha(t, x, tk, om, gap, coef, slope, q, drop)
        if q is not None:
            self._add_q_sums(tk, om, coef, slope, E)
        self.latest = self._estimate(vk, q is not None)
        return self.latest

    def _cadence(self) -> int:
        """Ticks between the estimator's updates: a quarter of the file's pitch period at the
        tick rate, 1 to :data:`_CADENCE_MAX`."""
        per_tick = self._omega * self._tick_dt  # rad of phase per tick
        if not per_tick > 0.0:
            return 1
        return max(1, min(_CADENCE_MAX, int(0.5 * math.pi / per_tick)))

    def _restart(self, sig: SignalSums) -> bool:
        """When a signal (re)started (its first samples, or after a gap): both sums start again
        from its first stamp, so that every term of an equation covers the same stamps. Whether
        the sums were cleared."""
        cleared = False
        if sig.restarted:
            sig.restarted = False
            if self._start is None or sig.start > self._start:
                if self._start is not None:
                    self._alpha.S[:] = 0.0
                    self._w2[:] = 0.0
                    self._q.S[:] = 0.0
                    self._cov = None
                    cleared = True
                self._start = sig.start
                self._start_phase = self._phase + float(
                    arc_phase(np.array([sig.start]), float(self._tick_t), self._arc)[0]
                )
        return cleared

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
            self._start_phase = self._phase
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
            wc = CROSSOVER * om
            k = (float(self._coef[0]) if self._coef is not None else 0.0) + wc
            var = (wc * wc * noise * noise + nq2) / (k * k + (KAPPA * om) ** 2)
            var1 = (wc * wc * noise * noise + nq2) / (k * k + om * om)
        else:
            var = np.full(KAPPA.size, noise * noise)
            var1 = noise * noise
        band = om * float(KAPPA[1] - KAPPA[0]) * self._h[0] / math.pi
        return band_excitation(S_k, S_trim, Q, var, var1, band)

    def _combine(self, vk: K.VehicleConstants, with_q: bool) -> np.ndarray:
        """The equation's transforms, nκ × 6 complex: the regressors Φ (3 columns), y, and
        the stiffness and trim moment columns of :meth:`_excitation`, each a sum of the sums'
        terms times the window's (:data:`_RAMP_TERMS`) in one product. Without q (Eq 4):
        Φ = (k₁α, gα̇ + c_q α, 1), y = α̈ + b₀α̇ + c₀α, stiffness k₁α; with q (Eq 3): Φ = (k₁α_f,
        g q − (1 − r) g a α_f, k₁), y = q̇, stiffness k₁α_f (module doc)."""
        r = ratio_of(vk)
        got = self._columns
        if got is None or got[0] != with_q or got[1] != r:
            M = np.zeros((12, 6))
            if with_q:
                M[6, 0], M[11, 1], M[4, 1], M[5, 2], M[10, 3], M[6, 4] = 1, 1, r - 1.0, 1, 1, 1
            else:
                M[1, 0], M[2, 1], M[9, 1], M[3, 2], M[1, 4] = 1, 1, 1, 1, 1
                M[[0, 7, 8], 3] = 1.0
            M[5, 5] = 1.0
            W = (M[:, None, :] * _RAMP_TERMS[None, :, None]).reshape(-1, 6).astype(complex)
            got = self._columns = (with_q, r, W)
        n = KAPPA.size
        return self._S.reshape(12, n, -1).transpose(1, 0, 2).reshape(n, -1) @ got[2]

    def _estimate(self, vk: K.VehicleConstants, with_q: bool) -> Identification:
        sn, snw = self._noise
        if not snw > 0.0:
            return NOT_IDENTIFIED
        noise = math.sqrt(sn / snw / _NOISE_D3)
        C = self._combine(vk, with_q)
        excitation, n_power = self._excitation(C[:, 4], C[:, 5], noise, with_q)
        cycles = self._cycles
        base = Identification(
            excitation=excitation, cycles=cycles, alpha_noise_std=noise, pitch_rate=with_q
        )
        if not (excitation >= self.min_excitation and cycles >= 1.0):
            return base
        phi, y = C[:, :3], C[:, 3]
        lam = self._noise_shape(vk, with_q, noise)
        rms2 = float(np.vdot(lam, lam).real) / lam.size
        lam *= 1.0 / math.sqrt(rms2)
        floor = 0.0
        k1 = float(self._coef[2]) if self._coef is not None else 0.0
        if not with_q and k1 > 0.0:  # the α noise's own equation error (module doc)
            floor = noise * noise * float(_W2_TERMS @ self._w2) * rms2 / (k1 * k1)
        corr, taper, n_real = self._band(cycles)
        gram = None
        if with_q:  # the fused α's noise in the stiffness column (errors in the variables)
            gram = np.zeros((3, 3))
            gram[0, 0] = n_power
        fit = fourier_fit(phi, y, corr, taper, n_real, gram, lam, floor)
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
