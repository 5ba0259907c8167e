"""The frequency-domain regression of the in-flight identification (:mod:`.identify`): the
window of the transforms, their correlation over κ, the least-squares fit with its bounds for
coloured residuals, and the gain of the central differences in the band.

Stated in docs/equations.md, "In-flight identification". Pure numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "KAPPA",
    "RAMP",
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
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Least squares of the complex equations ``y`` ≈ ``phi`` θ (nκ, nκ × p; θ real) with the
    residual correlation ``corr`` (nκ × nκ): (θ, its covariance (module doc), the condition
    number of the column-scaled normal matrix), or None when singular. ``noise_gram`` (p × p):
    the expected Re(NᴴN) of the noise N in the columns, taken out of the normal matrix (the
    bias-compensated least squares of errors in the variables: a noisy column's own noise
    power would shrink its coefficient by the noise's share of it)."""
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
    s2 = float(v.real @ v.real + v.imag @ v.imag) / dof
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
    small = np.abs(z) < 1e-8
    zs = np.where(small, 1.0, z)
    g1 = np.where(small, 1.0, zs / np.sinh(zs))
    s2 = np.sinh(0.5 * zs)
    g2 = np.where(small, 1.0, (0.5 * zs) ** 2 / (s2 * s2))
    return g1, g2


def tustin_low_pass(
    x0: float, inp: np.ndarray, prev_inp: np.ndarray, dt: np.ndarray, k: float, omega: float
) -> np.ndarray:
    """The samples of ẋ = −kx + u(t) from x0 (rad) for the inputs ``inp`` (their previous ones
    ``prev_inp``, steps ``dt`` s; k 1/s) by Tustin's rule prewarped at ``omega`` (rad/s):
    s → C(1 − z⁻¹)/(1 + z⁻¹), C = ω/tan(ωΔt/2), exact in gain and phase at ω and at DC (a plain
    trapezoid makes the integral (ωΔt)²/12 small in the band)."""
    half = np.minimum(0.5 * omega * dt, 1.5)
    inv_c = np.where(half > 1e-8, np.tan(half) / max(omega, 1e-300), 0.5 * dt)  # 1/C
    lam = (1.0 - k * inv_c) / (1.0 + k * inv_c)
    u = (inp + prev_inp) * inv_c / (1.0 + k * inv_c)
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
