"""The frequency-domain regression of the in-flight identification (:mod:`.identify`): the
window of the transforms, their correlation over κ, the least-squares fit with its bounds for
coloured residuals, and the gain of the central differences in the band.

Stated in docs/equations.md, "In-flight identification". Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "KAPPA",
    "RAMP",
    "arc_phase",
    "band_excitation",
    "correlation_of",
    "difference_gain",
    "difference_gain_of",
    "fourier_fit",
    "tustin_low_pass",
    "window",
]

#: multiples of the file's pitch frequency the equations are transformed at (the band where the
#: oscillation is when the file's C_mα is off by up to a factor 3)
KAPPA = np.linspace(0.55, 1.8, 26)
RAMP = 1.0  # γ of the window's rise from now, per radian of phase (:func:`window`)
_COND_MAX = 1e8


def window(psi: np.ndarray, beta: float) -> np.ndarray:
    """The weight at phase ``psi`` (rad, <= 0) before now: e^(βψ)(1 − e^(γψ))³, γ = :data:`RAMP`
    (forgetting rate ``beta`` per radian; it vanishes at now with two derivatives, so that the
    newest samples' noise does not leak into the band through a step)."""
    return np.exp(beta * psi) * (1.0 - np.exp(RAMP * psi)) ** 3


_RAMP_TERMS = np.array([1.0, -3.0, 3.0, -1.0])  # (1 − x)³: the window as four exponentials


def correlation_of(kappa: np.ndarray, beta: float) -> np.ndarray:
    """C_kl = ∫w²e^(−i(κ_k − κ_l)ψ)dψ / ∫w²dψ over ψ <= 0, w = :func:`window`: the correlation
    of the weighted transforms of white noise at the multiples ``kappa`` of the phase,
    forgetting rate ``beta`` per radian (module doc). w² is a sum of exponentials e^(sψ), whose
    integral against e^(−iΔψ) is 1/(s − iΔ)."""
    j = np.arange(_RAMP_TERMS.size)
    c = np.multiply.outer(_RAMP_TERMS, _RAMP_TERMS).ravel()
    rate = (2.0 * beta + RAMP * np.add.outer(j, j)).ravel()
    d = kappa[:, None] - kappa[None, :]
    spec = (c / (rate - 1j * d[..., None])).sum(axis=-1)
    return spec / float((c / rate).sum())


def fourier_fit(
    phi: np.ndarray,
    y: np.ndarray,
    corr: np.ndarray,
    taper: np.ndarray | None = None,
    n_real: float | None = None,
    noise_gram: np.ndarray | None = None,
    shape: np.ndarray | None = None,
    noise_floor: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Least squares of the complex equations ``y`` ≈ ``phi`` θ (nκ, nκ × p; θ real) with the
    residual correlation ``corr`` (nκ × nκ; times diag(``shape``) on the left and its conjugate
    on the right when ``shape``, nκ, is given): (θ, its covariance (module doc), the condition
    number of the column-scaled normal matrix), or None when singular. ``noise_gram`` (p × p):
    the expected Re(NᴴN) of the noise N in the columns, taken out of the normal matrix (the
    bias-compensated least squares of errors in the variables: a noisy column's own noise
    power would shrink its coefficient by the noise's share of it). ``noise_floor``: the least
    residual power per equation and unit ``shape`` the bound takes (E|v_k|²/|shape_k|² of the
    noise the equations are known to carry, when the residuals' own, with few degrees of
    freedom, can fall below it by chance).

    For speed the p × p algebra is done on Python floats (3 × 3 unrolled), the sandwich's
    middle Re(ΦᴴCΦ) as Re(ΨᴴCΨ), Ψ = diag(shape)ᴴΦ, and the residuals' Bartlett part ZᵀRZ as
    (Z∘r)ᵀ taper (Z∘r) (test/monitor/test_identify_fast.py holds it to the direct form)."""
    n, p = phi.shape
    ph = phi.conj().T
    M = (ph @ np.column_stack((phi, y))).real.tolist()  # Re Φᴴ[Φ y]
    G = [row[:p] for row in M]
    if noise_gram is not None:
        G = [
            [g - e for g, e in zip(rg, re, strict=True)]
            for rg, re in zip(G, noise_gram.tolist(), strict=True)
        ]
    d = [G[i][i] for i in range(p)]
    if not all(x > 0.0 for x in d):
        return None
    scale = [math.sqrt(x) for x in d]
    Gs = [
        [g / (si * sj) for g, sj in zip(row, scale, strict=True)]
        for row, si in zip(G, scale, strict=True)
    ]
    Gs_inv = _inverse(Gs)
    if Gs_inv is None:
        return None
    cond = _norm1(Gs) * _norm1(Gs_inv)
    if not cond < _COND_MAX:
        return None
    Ginv = [
        [g / (si * sj) for g, sj in zip(row, scale, strict=True)]
        for row, si in zip(Gs_inv, scale, strict=True)
    ]
    b = [row[p] for row in M]
    theta = np.array([sum(g * x for g, x in zip(row, b, strict=True)) for row in Ginv])
    v = y - phi @ theta
    if shape is None:
        B = (ph @ (corr @ phi)).real.tolist()
        trace = float(np.trace(corr).real)
    else:
        psi = shape.conj()[:, None] * phi
        B = (psi.conj().T @ (corr @ psi)).real.tolist()
        trace = float((shape.real**2 + shape.imag**2) @ corr.diagonal().real)
    GB = _mm(Ginv, B)
    dof = trace - 0.5 * sum(GB[i][i] for i in range(p))
    if not dof > 0.0:
        return None
    r = v.view(np.float64)  # the real and imaginary parts, interleaved
    half_s2 = 0.5 * max(float(r @ r) / dof, noise_floor)
    cov = [[half_s2 * x for x in row] for row in _mm(GB, Ginv)]
    if taper is not None:  # the residuals' own correlation over neighbouring κ (Bartlett)
        Z = np.ascontiguousarray(phi).view(np.float64).reshape(n, p, 2)
        Y = Z.transpose(0, 2, 1).reshape(2 * n, p) * r[:, None]
        small = n_real / (n_real - p) if n_real is not None and n_real > p + 1.0 else n / dof
        cov_e = _mm(_mm(Ginv, (Y.T @ (taper @ Y)).tolist()), Ginv)
        cov_e = [[x * small for x in row] for row in cov_e]
        for i in range(p):
            cov_e[i][i] = max(cov[i][i], cov_e[i][i])
        cov = cov_e
    return theta, np.array(cov), cond


def _mm(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    """The product of two p × p matrices (lists of rows; 3 × 3 unrolled)."""
    if len(a) != 3:
        return (np.array(a) @ np.array(b)).tolist()
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return [
        [x * b00 + y * b10 + z * b20, x * b01 + y * b11 + z * b21, x * b02 + y * b12 + z * b22]
        for x, y, z in a
    ]


def _norm1(a: list[list[float]]) -> float:
    """The largest column sum of |a|."""
    return max(sum(abs(x) for x in col) for col in zip(*a, strict=True))


def _inverse(m: list[list[float]]) -> list[list[float]] | None:
    """The inverse of the p × p matrix ``m`` (lists of rows; 3 × 3 by its cofactors), None when
    singular."""
    if len(m) != 3:
        try:
            return np.linalg.inv(np.array(m)).tolist()
        except np.linalg.LinAlgError:
            return None
    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if det == 0.0 or not math.isfinite(det):
        return None
    k = 1.0 / det
    return [
        [A * k, (c * h - b * i) * k, (b * f - c * e) * k],
        [B * k, (a * i - c * g) * k, (c * d - a * f) * k],
        [C * k, (b * g - a * h) * k, (a * e - b * d) * k],
    ]


def difference_gain(omega: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The inverse gains of the central first and second differences at ``omega`` (rad/s) on
    a step of ``h`` (s): ωh/sin ωh and (ωh/2)²/sin²(ωh/2); the transforms of the differenced
    terms are multiplied by them, so that the derivatives are exact in the band."""
    x = omega * h
    with np.errstate(invalid="ignore", divide="ignore"):
        g1 = np.where(x > 1e-8, x / np.sin(x), 1.0)
        s2 = np.sin(0.5 * x)
        g2 = np.where(x > 1e-8, (0.5 * x) ** 2 / (s2 * s2), 1.0)
    return g1, g2


def difference_gain_of(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse gains of the central first and second differences on a test function
    e^(st) (the transforms' exponentials, :func:`window` times e^(−iκφ)) at ``z`` = s h
    (complex; h the sample step, s). Summed by parts, Σ e^(st_i)(x_(i+1) − x_(i−1))/(2h)·h
    = −Σ x_i e^(st_i) sinh z while the exact ∫e^(st)ẋ dt = −z Σ x_i e^(st_i): the inverse gains
    are z/sinh z and (z/2)²/sinh²(z/2) (for s = −iω those of :func:`difference_gain`; the
    window's decaying terms, rates up to 3 per radian of phase, need their own)."""
    z = np.asarray(z, dtype=complex)
    if z.size and float(np.abs(z).min()) >= 1e-8:  # (the usual case: no limit to take)
        half = 0.5 * z
        s2 = np.sinh(half)
        return z / np.sinh(z), half * half / (s2 * s2)
    small = np.abs(z) < 1e-8
    zs = np.where(small, 1.0, z)
    g1 = np.where(small, 1.0, zs / np.sinh(zs))
    s2 = np.sinh(0.5 * zs)
    g2 = np.where(small, 1.0, (0.5 * zs) ** 2 / (s2 * s2))
    return g1, g2


def arc_phase(
    tt: np.ndarray, tk: float, arc: tuple[float, float, float, float, float]
) -> np.ndarray:
    """The file's phase at the stamps ``tt`` (s) relative to the update at ``tk`` (rad) over
    the update's ``arc`` = (span s, phase Δφ rad, the file's √c at the last update and now, the
    mean rate Δφ/span, rad/s): the cubic Hermite interpolant of those ends, so that the phase
    and its rate run on continuously from update to update (with the mean rate alone the phase
    has a kink at each update, and the window a kink or a step: white noise leaks through the
    second difference's 1/h² at each into the band, 1000 times the equation error's noise power
    in the re-entry probe's first cycles, where √c doubles every 4 s); the mean rate alone when
    the span is 0 or an end's rate is outside (0, 3) times it (the cubic would not be
    monotone)."""
    span, dphi, w0, w1, om = arc
    tau = tt - tk
    if not (span > 0.0 and 0.0 < w0 < 3.0 * om and 0.0 < w1 < 3.0 * om):
        return tau * om
    # ψ(τ) = w1 τ + a τ² + b τ³: ψ(−span) = −Δφ and ψ'(−span) = w0 (the cubic Hermite, Horner)
    m1 = (w1 * span - dphi) / (span * span)
    m2 = (w0 - w1) / span
    b = (m2 + 2.0 * m1) / span
    a = 3.0 * m1 + m2
    return tau * (w1 + tau * (a + tau * b))


def tustin_low_pass(
    x0: float, inp: np.ndarray, prev_inp: np.ndarray, dt: np.ndarray, k: float, omega: float
) -> np.ndarray:
    """The samples of ẋ = −kx + u(t) from x0 (rad) for the inputs ``inp`` (their previous ones
    ``prev_inp``, steps ``dt`` s; k 1/s) by Tustin's rule prewarped at ``omega`` (rad/s):
    s → C(1 − z⁻¹)/(1 + z⁻¹), C = ω/tan(ωΔt/2), exact in gain and phase at ω and at DC (a plain
    trapezoid makes the integral (ωΔt)²/12 small in the band)."""
    half = np.minimum(0.5 * omega * dt, 1.5)
    if float(half.min()) > 1e-8:  # (the usual case)
        inv_c = np.tan(half) / max(omega, 1e-300)
    else:
        inv_c = np.where(half > 1e-8, np.tan(half) / max(omega, 1e-300), 0.5 * dt)  # 1/C
    kc = k * inv_c
    den = 1.0 + kc
    lam = (1.0 - kc) / den
    u = (inp + prev_inp) * inv_c / den
    P = np.cumprod(lam)
    return P * (x0 + np.cumsum(u / P))


def band_excitation(
    S_k: np.ndarray, S_trim: np.ndarray, Q: float, var: np.ndarray, var1: float, band: float
) -> tuple[float, float]:
    """(excitation, expected noise power Σ_κ E|N(κ)|²) of a column's transforms ``S_k`` (nκ):
    less their least-squares multiple of the trim's ``S_trim`` (the window's leak of the mean
    into the band), RMS² = band·(Σ|X|²/Q − Σ var) by Parseval over the κ grid (band = ωΔκh/π,
    h the sample step, s; Q = Σ(fw)²Δt² the noise power of a transform per unit variance),
    divided by the noise variance ``var1`` at κ = 1; ``var`` (nκ) the noise's per-sample
    variance at κω."""
    n_t = float(np.vdot(S_trim, S_trim).real)
    osc = S_k - (float(np.vdot(S_trim, S_k).real) / n_t) * S_trim if n_t > 0.0 else S_k
    power = float(np.vdot(osc, osc).real) / Q
    n_var = float(np.sum(var))
    rms2 = band * (power - n_var)
    if not rms2 > 0.0:
        return 0.0, Q * n_var
    return (float(np.sqrt(rms2 / var1)) if var1 > 0.0 else float("inf")), Q * n_var
