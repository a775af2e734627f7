"""Prescribed performance: funnel (eq. 7) and error transformation (eq. 8-9).

ζ(t) = (μ₀ − μ∞) e^(−ρt) + μ∞ bounds each position-error component |ω| < ζ.
With q = ω/ζ the transformed error is e = ln((ζ+ω)/(ζ−ω)) = 2 artanh(q), and
ė = Γ + ν ω̇ with ν = 2ζ/(ζ² − ω²) and Γ = −2ω ζ̇/(ζ² − ω²) (the printed Γ lost its minus).
"""

from ppcrl.core.jit import jit_inline
from ppcrl.core.libm import exp, log

#: |q| is clipped to 1 − Q_EDGE so that e and ν stay finite at and beyond the funnel edge.
Q_EDGE = 1e-9


@jit_inline
def funnel(t: float, mu0: float, mu_inf: float, rho: float) -> tuple[float, float]:
    """Funnel radius ζ (m) and its rate ζ̇ (m/s) at time t (s), eq. (7)."""
    d = (mu0 - mu_inf) * exp(-rho * t)
    return d + mu_inf, -rho * d


@jit_inline
def transform(omega: float, zeta: float) -> tuple[float, float, float]:
    """Transformed error e, gain ν = ∂e/∂ω (1/m) and raw ratio q = ω/ζ, eq. (8).

    q is returned unclipped so that callers can count |q| ≥ 1 as a funnel violation; e and ν
    use q clipped to ±(1 − Q_EDGE), so they are finite for any finite input.
    """
    # two divisions, not four: 1/ζ (which the law's feed-forward and the metrics share when
    # inlined together) and 1/(1 − q²); (1 + q)/(1 − q) = (1 + q)²/(1 − q²)
    iz = 1.0 / zeta
    q = omega * iz
    qc = min(max(q, -1.0 + Q_EDGE), 1.0 - Q_EDGE)
    inv = 1.0 / ((1.0 - qc) * (1.0 + qc))
    e = log((1.0 + qc) * (1.0 + qc) * inv)
    nu = 2.0 * inv * iz
    return e, nu, q


@jit_inline
def gamma(omega: float, zeta: float, zeta_dot: float) -> float:
    """Γ = −2 ω ζ̇ / (ζ² − ω²) (1/s), the funnel's own contribution to ė, eq. (9)."""
    qc = min(max(omega / zeta, -1.0 + Q_EDGE), 1.0 - Q_EDGE)
    return -2.0 * qc * zeta_dot / (zeta * (1.0 - qc * qc))
