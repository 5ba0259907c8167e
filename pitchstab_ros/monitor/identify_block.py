"""One update's samples into the in-flight identification's transform sums (:mod:`.identify`).

At each update of the estimator the α (and q) samples since the last one are differenced (central
differences; their gain on the sums' exponentials undone, :func:`.identify_fit.difference_gain_of`),
multiplied by the equation's factors (exponential between the updates,
:func:`.identify_signal.factor_slopes`) and transformed with the test functions times the
window, e^(ψ(β + jγ − iκ)), ψ the file's phase relative to the update at t_k
(:func:`.identify_fit.arc_phase`), into the sums of
:class:`.identify_signal.SignalSums` (module doc of :mod:`.identify`).

For speed (issue 13's tick budget) the n × nκ × 4 kernel is never formed: the factors times the
window's four real exponentials (rows × 4 × n) are multiplied by the complex test functions
(n × nκ, viewed as n × 2nκ reals) in one real matrix product; the test functions at the κ grid
(a linear one) are e^(−iκ₀ψ) times the powers of e^(−iΔκψ), a cumulative product. The test
functions are shared by α and q when their stamps are the same, and q's two terms go into α's
product when their weights are the same too (no kick left out). Both the rounding of the
cumulative product (25 complex products: a few units of 1e-15) and the order of the sums differ
from the direct product; test/monitor/test_identify_fast.py holds them to the direct form.

Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from .identify_fit import KAPPA, RAMP, arc_phase, difference_gain_of, tustin_low_pass
from .identify_signal import factors_along

__all__ = ["BlockSums", "test_functions"]

CROSSOVER = 0.2  # the fused α's crossover from the vane to the gyro, in units of √c_file
KICK = 8.0  # a second difference of q beyond this many RMS of the past ones is a kick
_NK = KAPPA.size
_K0 = -1j * float(KAPPA[0])
_DK = -1j * float(KAPPA[1] - KAPPA[0])
_NT = 4  # the window's exponentials (identify_fit._RAMP_TERMS)
# α's ten terms: factor (a row of tick_coefficients, 6: 1) times signal (α̈, α, α̇, 1, α_f).
# 0: α̈; 7, 8: b₀α̇, c₀α (Eq 4 at D = C_mα = 0 is 0 + 7 + 8; the differences apart: their gains
# in the band are undone as they are added); 1: k₁α (Eq 6, (V/L)²μσ(−C_mα)); 2: gα̇ (Eq 5,
# −(V/L)μσD) and 9: c_q α (Eq 6, C_mq); 3: the trim; 4: g a α_f (the moment equation's C_mα̇ γ̇,
# times −(1 − r)); 5: k₁ (trim moment C_m0); 6: k₁α_f (the moment equation's stiffness, Eq 3).
_FACTOR = np.array([6, 2, 3, 6, 5, 2, 2, 0, 1, 4])
_SIGNAL = np.array([0, 1, 2, 3, 4, 3, 4, 2, 1, 1])
_FACTOR_Q = np.append(_FACTOR, (6, 3))  # with q's q̇ (times 1) and g q (Eq 3)
_SIGNAL_Q = np.append(_SIGNAL, (5, 6))
try:  # np.interp's compiled core, without its argument conversions (float64 1-D given here)
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - numpy < 2
    _interp = np.interp


def test_functions(psi: np.ndarray) -> np.ndarray:
    """e^(−iκψ) at the phases ``psi`` (rad, n) and every κ of :data:`KAPPA`, n × nκ complex:
    e^(−iκ₀ψ)·(e^(−iΔκψ))^j by a cumulative product (KAPPA is a linear grid)."""
    E = np.empty((psi.size, _NK), dtype=complex)
    E[:, 0] = np.exp(psi * _K0)
    E[:, 1:] = np.exp(psi * _DK)[:, None]
    return np.cumprod(E, axis=1, out=E)


test_functions.__test__ = False  # (not a pytest test)


class BlockSums:
    """The part of :class:`.identify.Identifier` that adds an update's samples to its sums (it
    holds the state named here; see :meth:`.identify.Identifier.clear`)."""

    def _kernel(
        self, tt: np.ndarray, span: np.ndarray, tk: float, om: float, E: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(the window's four real exponentials times the trapezoid weights and the rise from
        the start of the data, 4 × n; the test functions, n × nκ (``E`` when given); the
        phases ψ (rad, n); the weights w (s, n)): the factors of the sums' exponentials
        e^(ψ(β + jγ − iκ))·w (:func:`.identify_fit.window`'s ramp the other way)."""
        psi = arc_phase(tt, tk, self._arc)  # the file's phase relative to the tick, rad (<= 0)
        w = 0.5 * span
        u = (psi + (self._phase - self._start_phase)) * RAMP  # the phase since the start
        if u.size and float(u[0]) < 40.0:
            w = w * (1.0 - np.exp(-np.maximum(u, 0.0))) ** 3
        R = np.exp(np.multiply.outer(self._rates, psi))
        R *= w
        if E is None:
            E = test_functions(psi)
        return R, E, psi, w

    def _transform(self, X: np.ndarray, R: np.ndarray, E: np.ndarray) -> np.ndarray:
        """Σ_i X_ci R_ji E_iκ of the rows ``X`` (c × n): c × nκ × 4 complex, the layout of the
        sums (κ-major)."""
        c = X.shape[0]
        XR = (X[:, None, :] * R[None, :, :]).reshape(c * _NT, -1)
        P = XR @ E.view(np.float64)  # (c·4) × 2nκ: the real and imaginary parts
        return P.view(complex).reshape(c, _NT, _NK).transpose(0, 2, 1)

    def _gains(self, om: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The inverse gains of the central first and second differences on each of the sums'
        exponentials e^(ψs) (ψ = om (t − tk), the window's four terms times e^(−iκψ)), sample
        step ``h`` (s) and phase rate ``om`` (rad/s) of this update (:func:`difference_gain_of`),
        nκ × 4: the sums of the differenced terms are multiplied by them as they are added. The
        last one is kept (α and q usually share their step)."""
        key = om * h
        got = self._gain_memo
        if got is None or got[0] != key or got[1] is not self._s:
            z = self._s * key
            got = (key, self._s, *(g.reshape(_NK, _NT) for g in difference_gain_of(z)))
            self._gain_memo = got
        return got[2], got[3]

    def _fused(self, T, A, q, a, om) -> np.ndarray:
        """α through the complementary filter α̇_f = q − aα_f + ω_c(α − α_f) (the kinematics
        of Eq 2 with the measured q; ω_c = :data:`CROSSOVER` √c_file) at the stamps ``T`` of
        the α samples ``A``: in the band of the pitch oscillation it is the integrated gyro, the
        vane's noise reduced by ω_c/ω (module doc of :mod:`.identify`). Gravity's g cos γ/V is
        left out: it only offsets α_f by a slowly varying trim (the trim moment's column takes
        it). Tustin's rule prewarped at the file's frequency
        (:func:`.identify_fit.tustin_low_pass`)."""
        carried = int(T.searchsorted(self._af_t, side="right"))
        old = self._af[self._af.size - carried :] if carried else self._af[:0]
        Tn, An = T[carried:], A[carried:]
        if Tn.size == 0:
            return old
        qn = _interp(Tn, q[0], q[1])
        wc = CROSSOVER * om
        if carried:
            t0, x0, (q0, a0) = T[carried - 1], float(old[-1]), self._af_in
        else:
            t0, x0, q0, a0 = float(Tn[0]), float(An[0]), float(qn[0]), float(An[0])
        inp = qn + wc * An
        prev_inp = np.empty_like(inp)
        prev_inp[0] = q0 + wc * a0
        prev_inp[1:] = inp[:-1]
        dt = np.empty_like(Tn)
        dt[0] = Tn[0] - t0
        np.subtract(Tn[1:], Tn[:-1], out=dt[1:])
        xf = tustin_low_pass(x0, inp, prev_inp, dt, a + wc, om)
        Af = np.concatenate((old, xf))
        self._af, self._af_t, self._af_in = Af[-3:], float(T[-1]), (float(qn[-1]), float(An[-1]))
        return Af

    def _terms(self, T, A, s, span, tt, tk, coef, slope, q, om, blk) -> tuple:
        """(α's ten terms at the stamps ``tt`` (and q's two when ``blk``, q's block of the same
        stamps and weights, is given), the factors along the stamps, 7 × n)."""
        m = span.size
        a = A[2:-1]
        # the factors along the stamps (tick_coefficients' six, then 1) ...
        Kc = np.empty((7, m))
        factors_along(coef, slope, tt - tk, Kc[:6])
        Kc[6] = 1.0
        # ... and the signals they multiply: α̈, α, α̇, 1, α_f (α without q); q̇, q when q's
        # terms go into the same product (the same stamps and weights: q's sums, rows 10, 11)
        Y = np.empty((5 if blk is None else 7, m))
        np.subtract(s[1:], s[:-1], out=Y[0])
        Y[0] *= 2.0
        Y[0] /= span
        Y[1] = a
        np.subtract(A[3:], A[1:-2], out=Y[2])
        Y[2] /= span
        Y[3] = 1.0
        if q is not None and q[0].size:
            Y[4] = self._fused(T, A, q, float(coef[0]), om)[2:-1]
        else:
            Y[4] = a
        if blk is not None:
            Q, span_q = blk[1], blk[2]
            np.subtract(Q[3:], Q[1:-2], out=Y[5])
            Y[5] /= span_q  # q̇, Eq 3
            Y[6] = Q[2:-1]
            X = Kc[_FACTOR_Q] * Y[_SIGNAL_Q]  # and hσρV q
            self._q_block = None  # (its noise is added in _add_q_sums)
            self._q_noise_only = blk
        else:
            X = Kc[_FACTOR] * Y[_SIGNAL]  # the terms (_FACTOR's comment)
        return X, Kc

    def _add_alpha(self, t, x, tk, om, gap, coef, slope, q, drop) -> np.ndarray | None:
        """Add the α samples up to ``tk`` to the sums (Eq 4's terms and the moment equation's
        α columns, module doc of :mod:`.identify`), the window² sums of the stiffness column
        and the noise's third differences; returns the test functions at their stamps (for q)
        or None when nothing was added."""
        got = self._alpha.take(t, x, tk, gap, 3)
        self._q_dropped = self._restart(self._alpha)
        if got is None:
            return None
        T, A = got  # the samples i = 2 .. n-2 are this tick's (centred differences)
        span = T[3:] - T[1:-2]
        wspan = span  # the trapezoid weights (times 2)
        tt = T[2:-1]
        if drop is not None:  # the stamps of a kick in q: left out of every term
            wspan = np.where((tt >= drop[0]) & (tt <= drop[1]), 0.0, span)
        dA = A[1:] - A[:-1]
        s = dA[1:] / (T[2:] - T[1:-1])
        m = span.size
        self._h[0] = 0.5 * (float(span.sum()) / m)  # the sample step, s
        blk = self._q_block
        joint = (
            blk is not None and not self._q_dropped and _same(tt, blk[4]) and _same(wspan, blk[3])
        )
        X, Kc = self._terms(T, A, s, span, tt, tk, coef, slope, q, om, blk if joint else None)
        k1 = Kc[2]
        R, E, psi, w = self._kernel(tt, wspan, tk, om, None)
        XW = self._transform(X, R, E)
        g1, g2 = self._gains(om, self._h[0])  # the differences' gains in the band, exact
        XW[0] *= g2
        XW[2] *= g1
        XW[7] *= g1
        if joint:
            XW[10] *= self._gains(om, self._h[1])[0]
            self._S.reshape(12, _NK, _NT).__iadd__(XW)
        else:
            self._alpha.S.reshape(10, _NK, _NT).__iadd__(XW)
        kw = k1 * w
        self._w2 += (kw * kw) @ np.exp(np.multiply.outer(psi, self._rates2))
        d2 = dA[1:] - dA[:-1]
        d3 = d2[1:] - d2[:-1]
        wn = np.exp(self._beta * (T[3:] - tk) * om)
        self._noise = (self._noise[0] + float(wn @ (d3 * d3)), self._noise[1] + float(wn.sum()))
        return E if self._tt_q is not None and _same(tt, self._tt_q) else None

    def _add_q(self, t, x, tk, om, gap, coef, slope) -> tuple[float, float] | None:
        """Add the q samples to the sums of the moment equation; returns the stamps (s) around
        a kick left out (None when none): a step of q (an impulsive moment, Eq 3 does not hold
        across it) is a second difference of q beyond :data:`KICK` RMS of the past ones. The
        test functions are made in :meth:`_add_q_sums` (after α's, which they share)."""
        self._q_block = None
        got = self._q.take(t, x, tk, gap, 3)
        self._restart(self._q)
        self._tt_q = None
        if got is None:
            return None
        T, Q = got  # the samples i = 2 .. n-2 are this tick's
        span = T[3:] - T[1:-2]
        tt = T[2:-1]
        dQ = Q[1:] - Q[:-1]
        d2 = Q[2:] - 2.0 * Q[1:-1] + Q[:-2]  # centred at 1 .. n-2
        sq, sw = self._q_d2
        drop = None
        wspan = span
        if sw > 0.0:
            thr = KICK * math.sqrt(sq / sw)
            if float(np.abs(d2).max()) > thr:
                big = np.zeros(T.size, dtype=bool)
                big[1:-1] = np.abs(d2) > thr
                near = big[1:-2] | big[2:-1] | big[3:]  # a point whose difference spans the step
                wspan = np.where(near, 0.0, span)
                hit = tt[near]
                h = float(span.max())
                drop = (float(hit[0]) - 0.25 * h, float(hit[-1]) + 0.25 * h)
                d2 = d2[~big[1:-1]]
        if d2.size:
            wd = np.exp(self._beta * (T[-d2.size :] - tk) * om)
            self._q_d2 = (sq + float(wd @ (d2 * d2)), sw + float(wd.sum()))
        self._h[1] = 0.5 * (float(span.sum()) / span.size)
        self._q_block = (T, Q, span, wspan, tt, dQ)
        self._tt_q = tt
        return drop

    def _add_q_sums(self, tk, om, coef, slope, E) -> None:
        """The second half of :meth:`_add_q`: q̇ and hσρV q into the sums, the noise's third
        differences; ``E`` the test functions at q's stamps when α's are the same (else None)."""
        blk = self._q_block
        summed = blk is None
        if summed:  # (q's terms went into α's product: only its noise is left)
            blk, self._q_noise_only = self._q_noise_only, None
            if blk is None:
                return
        T, Q, span, wspan, tt, dQ = blk
        self._q_block = None
        d2 = dQ[1:] - dQ[:-1]
        d3 = d2[1:] - d2[:-1]
        wn = np.exp(self._beta * (T[3:] - tk) * om)
        self._q_noise = (
            self._q_noise[0] + float(wn @ (d3 * d3)),
            self._q_noise[1] + float(wn.sum()),
        )
        if summed or self._q_dropped:  # (dropped: α restarted the sums after q's were added)
            return
        X = np.empty((2, tt.size))
        np.subtract(Q[3:], Q[1:-2], out=X[0])
        X[0] /= span  # q̇, Eq 3
        tau = tt - tk  # hσρV along the stamps (identify_signal.factors_along's row 3)
        np.multiply(tau, float(slope[1][3]), out=X[1])
        np.exp(X[1], out=X[1])
        X[1] *= float(coef[3])
        if slope[0][3] != 0.0:
            X[1] += float(slope[0][3]) * tau
        X[1] *= Q[2:-1]  # hσρV q
        R, E, _psi, _w = self._kernel(tt, wspan, tk, om, E)
        XW = self._transform(X, R, E)
        XW[0] *= self._gains(om, self._h[1])[0]
        self._q.S.reshape(2, _NK, _NT).__iadd__(XW)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.size == b.size and bool((a == b).all())
