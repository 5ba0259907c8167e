"""Cost of each closed form of pitchstab_ros.physics beside scipy solve_ivp on the same problem.

Run: .venv/bin/python bench/bench_physics.py
Prints one table: median wall time of the closed form and of solve_ivp (DOP853, rtol 1e-11),
their ratio, and the accuracy the closed form reached against the integration.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test" / "physics"))

from physics_helpers import bounded_start, local_maxima
from physics_helpers import eq10_rhs as eq10

from pitchstab_ros.physics import (
    Vehicle,
    allen_solution,
    b_coefficient,
    c_coefficient,
    coasting_constants,
    coulomb_solution,
    critical_altitude_ascent,
    critical_altitude_descent,
    eq28_solution,
    kummer_solution,
    level_flight_thrust,
    wkb_envelope,
)
from pitchstab_ros.physics import coulomb as _coulomb

RTOL, ATOL = 1e-11, 1e-14
BETA = 1.0 / 7000.0


def median_time(fn, repeats: int, before=None) -> float:
    """Median wall time of fn() in seconds over ``repeats`` calls (``before`` runs untimed)."""
    times = []
    for _ in range(repeats):
        if before is not None:
            before()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def ivp(fun, span, y0, **kw):
    return solve_ivp(fun, span, y0, method="DOP853", rtol=RTOL, atol=ATOL, **kw)


ROWS: list[tuple[str, int, float, float, str]] = []


def row(name, n, t_closed, t_ivp, acc):
    ROWS.append((name, n, t_closed, t_ivp, acc))


def bench_wkb():
    v = Vehicle(100.0, 7.5, 0.0314, 0.2, 12.0, 0.3, -6.0, -4.0, -40.0)
    V0, rho0, A = 300.0, 1.0, 80.0
    mu0 = v.mu(rho0)

    def coeffs(t):
        V = V0 + A * t
        T = level_flight_thrust(v, V, rho0, A)
        Td = 2 * v.mass * mu0 * v.CD * V * A / v.reference_length
        return b_coefficient(v, V, rho0, T), c_coefficient(v, V, rho0, T, A, 0.0, Td)

    t = np.linspace(0.0, 5.0, 200)
    b, c = coeffs(t)
    K_b = v.CL_alpha + v.CD - v.sigma * (v.Cm_alphadot + v.Cm_q)
    bd = (A / v.reference_length) * mu0 * K_b - A * A / (V0 + A * t) ** 2

    L, sg = v.reference_length, v.sigma
    K_c0 = -sg * v.Cm_alpha - mu0 * sg * v.Cm_q * (v.CL_alpha + v.CD)
    K_e = v.CL_alpha + v.CD - sg * v.Cm_q

    def rhs(tt, s):  # Eqs 20-21 written out: the same b(t), c(t), without per-call checks
        V = V0 + A * tt
        bb = (V / L) * mu0 * K_b + A / V
        cc = (V / L) ** 2 * mu0 * (K_c0 + (A * L / (V * V)) * K_e) - (A / V) ** 2
        return [s[1], -bb * s[1] - cc * s[0]]

    assert abs(rhs(1.0, [0.0, 1.0])[1] + coeffs(1.0)[0]) < 1e-9
    tf = np.linspace(0.0, 5.0, 20001)
    sol = ivp(rhs, (0.0, 5.0), [1.0, 0.0], t_eval=tf)
    tp, peaks = local_maxima(tf, np.abs(sol.y[0]))
    t_ivp = median_time(lambda: ivp(rhs, (0.0, 5.0), [1.0, 0.0], t_eval=t), 3)
    for label, kw in (("WKB envelope (simple)", {}), ("WKB envelope (Liouville)", {"b_dot": bd})):
        env = wkb_envelope(t, b, c, **kw)
        ratio = peaks / np.interp(tp, t, env)
        acc = f"shape {np.ptp(ratio) / np.mean(ratio):.1e} rel"
        row(label, t.size, median_time(lambda kw=kw: wkb_envelope(t, b, c, **kw), 200), t_ivp, acc)


def bench_critical():
    k1, k2 = 15.78, 100.7  # finned missile, ascent
    k3 = k1 * k1
    from scipy import special

    Yp = math.log((2 / 0.8935769663) ** 2 * (k1 + k2))
    Y0 = Yp - 5.0
    z = 2 * math.sqrt(k1 + k2) * math.exp(-Y0 / 2)
    E = math.exp(k1 * math.exp(-Y0))
    init = [E * special.y0(z), E * (special.y1(z) * z / 2 - k1 * math.exp(-Y0) * special.y0(z))]

    def zero(Y, s):
        return s[0]

    def run_ivp():
        return ivp(eq10(k1, k2, k3), (Y0, Yp + 6), init, events=zero).t_events[0][-1]

    y_ivp = run_ivp() / BETA
    y_cf = critical_altitude_ascent(k1, k2, BETA)
    row(
        "critical altitude, ascent",
        1,
        median_time(lambda: critical_altitude_ascent(k1, k2, BETA), 2000),
        median_time(run_ivp, 5),
        f"{abs(y_cf - y_ivp):.1e} m",
    )
    k1, k2, k3 = 2.0, 40.0, -30.0
    Ytop, a, aY = bounded_start(k1, k2, k3)
    Ys = math.log(2 * k1 - k3 / k2 + math.sqrt(4 * k1 * k1 + (k3 / k2) ** 2))
    grid = np.linspace(Ys - 1.0, Ys + 1.0, 4001)

    def run_sonin():
        sol = ivp(eq10(k1, k2, k3), (Ytop, Ys - 1.5), [a, aY], dense_output=True)
        al, alY = sol.sol(grid)
        C = k2 * np.exp(-grid) + k3 * np.exp(-2 * grid)
        f = al * al + alY * alY / C
        i = int(np.argmin(f))

        def fY(Y):
            al, alY = sol.sol(Y)
            return al * al + alY * alY / (k2 * math.exp(-Y) + k3 * math.exp(-2 * Y))

        return minimize_scalar(
            fY, bounds=(grid[i - 2], grid[i + 2]), method="bounded", options={"xatol": 1e-10}
        ).x

    y_ivp = run_sonin() / BETA
    y_cf = critical_altitude_descent(k1, k2, k3, BETA)
    row(
        "critical altitude, descent (X*)",
        1,
        median_time(lambda: critical_altitude_descent(k1, k2, k3, BETA), 2000),
        median_time(run_sonin, 5),
        f"{abs(y_cf - y_ivp):.1e} m",
    )


def bench_eq10_solutions():
    Y = np.linspace(0.0, 5.0, 200)
    k1, k2 = 3.0, 200.0
    k3 = k1 * k1
    x0 = math.exp(-Y[-1])
    # Allen (exact here): start the integration at Y = 5 on alpha = J0(z) E, with its slope from
    # the Bessel identities (scipy j0, j1)
    from scipy import special

    z = 2 * math.sqrt(k1 + k2) * math.exp(-Y[-1] / 2)
    E = math.exp(k1 * x0)
    init = [E * special.j0(z), E * (special.j1(z) * z / 2 - k1 * x0 * special.j0(z))]

    def run_allen():
        return ivp(eq10(k1, k2, k3), (Y[-1], Y[0]), init, t_eval=Y[::-1]).y[0][::-1]

    ref = run_allen()
    got = allen_solution(Y, k1, k2, 1.0, 0.0)
    row(
        "Allen Bessel (k3 = k1^2)",
        Y.size,
        median_time(lambda: allen_solution(Y, k1, k2, 1.0, 0.0), 500),
        median_time(run_allen, 5),
        f"{np.max(np.abs(got - ref)):.1e} abs",
    )
    for label, (k1, k2, k3) in (
        ("Kummer exact (k3 > k1^2)", (2.0, 50.0, 10.0)),
        ("Kummer exact, probe k2=1.3e5", (6.21418, 130894.0, -119.152)),
    ):
        Yk = Y if k2 < 1e4 else np.linspace(2.5, 5.0, 200)
        Ytop, a, aY = bounded_start(k1, k2, k3)

        def run_k(k1=k1, k2=k2, k3=k3, Yk=Yk, Ytop=Ytop, a=a, aY=aY):
            return ivp(eq10(k1, k2, k3), (Ytop, Yk[0]), [a, aY], t_eval=Yk[::-1]).y[0][::-1]

        ref = run_k()
        got = kummer_solution(Yk, k1, k2, k3)
        row(
            label,
            Yk.size,
            median_time(lambda k1=k1, k2=k2, k3=k3, Yk=Yk: kummer_solution(Yk, k1, k2, k3), 3),
            median_time(run_k, 3),
            f"{np.max(np.abs(got - ref)):.1e} abs",
        )


def bench_coulomb():
    for label, (b0, c0, eta0, u) in (
        ("Coulomb Eq 23, lambda0=5 (inner)", (2.0, 100.0, 0.3, np.linspace(1.0, 2.5, 200))),
        ("Coulomb Eq 23, lambda0=30 (outer)", (1.0, 3600.0, 0.3, np.linspace(1.0, 2.5, 200))),
        ("Coulomb Eq 23, decelerating", (-1.0, 400.0, 1.0, np.linspace(1.0, 0.2, 200))),
    ):
        lam0 = 0.5 * math.sqrt(c0 - b0 * b0 / 4)
        e0 = b0 - 8 * lam0 * eta0

        def rhs(uu, s, b0=b0, c0=c0, e0=e0):
            return [s[1], -(b0 * uu + 1 / uu) * s[1] - (c0 * uu * uu + e0 - 1 / (uu * uu)) * s[0]]

        def run(u=u, rhs=rhs):
            return ivp(rhs, (u[0], u[-1]), [1.0, 0.0], t_eval=u).y[0]

        ref = run()
        t_ivp = median_time(run, 5)
        got = coulomb_solution(u, b0, c0, eta0)
        row(
            label + ", fast",
            u.size,
            median_time(
                lambda u=u, b0=b0, c0=c0, eta0=eta0: coulomb_solution(u, b0, c0, eta0), 200
            ),
            t_ivp,
            f"{np.max(np.abs(got - ref)):.1e} abs",
        )
        row(
            label + ", fast, new eta0",
            u.size,
            median_time(
                lambda u=u, b0=b0, c0=c0, eta0=eta0: coulomb_solution(u, b0, c0, eta0),
                100,
                before=_coulomb._inner_table.cache_clear,
            ),
            t_ivp,
            "same",
        )
        if label.endswith("(inner)"):
            got = coulomb_solution(u, b0, c0, eta0, method="mpmath")
            row(
                label + ", mpmath",
                u.size,
                median_time(
                    lambda u=u, b0=b0, c0=c0, eta0=eta0: coulomb_solution(
                        u, b0, c0, eta0, method="mpmath"
                    ),
                    2,
                ),
                t_ivp,
                f"{np.max(np.abs(got - ref)):.1e} abs",
            )
    u = np.linspace(1.0, 2.5, 200)
    b0, c0 = 2.0, 100.0

    def rhs0(uu, s):
        return [s[1], -(b0 * uu + 1 / uu) * s[1] - (c0 * uu * uu + b0 - 1 / (uu * uu)) * s[0]]

    def run0():
        return ivp(rhs0, (1.0, 2.5), [1.0, 0.0], t_eval=u).y[0]

    ref = run0()
    row(
        "Eq 28 (eta0 = 0)",
        u.size,
        median_time(lambda: eq28_solution(u, b0, c0), 500),
        median_time(run0, 5),
        f"{np.max(np.abs(eq28_solution(u, b0, c0) - ref)):.1e} abs",
    )


def bench_constants():
    v = Vehicle(300.0, 36.0, 0.785, 1.0, 0.4, 1.6, -0.1, 0.0, -0.05)
    g = np.radians(np.linspace(-80, -10, 200))
    t = median_time(lambda: coasting_constants(v, 1.225, BETA, g), 500)
    row("coasting constants (array)", g.size, t, math.nan, "-")


def main() -> None:
    bench_wkb()
    bench_critical()
    bench_eq10_solutions()
    bench_coulomb()
    bench_constants()
    print(
        f"{'closed form':50s} {'n':>4s} {'closed':>10s} {'solve_ivp':>10s} {'ratio':>9s}  accuracy"
    )
    for name, n, tc, ti, acc in ROWS:
        ratio = "" if math.isnan(ti) else f"{ti / tc:9.1f}"
        ivp_s = "" if math.isnan(ti) else f"{ti * 1e3:8.2f}ms"
        print(f"{name:50s} {n:4d} {tc * 1e3:8.3f}ms {ivp_s:>10s} {ratio:>9s}  {acc}")
    print("times: medians of repeated time.perf_counter runs; ratio = solve_ivp / closed form;")
    print("solve_ivp: DOP853 rtol 1e-11 atol 1e-14 on the ODE the closed form solves.")


if __name__ == "__main__":
    main()
