"""Per-sample error statistics the kernels accumulate into the metrics (`ppcrl.metrics`)."""

from ppcrl.core.jit import jit_internal


@jit_internal
def error_terms(w0, w1, w2, m0, m1, m2, z0, z1, z2, e0, e1, e2, mu_inf, rmax, rmax_m):
    """Sums over the three axes of one sample's ω², |ω|, e², |e|, q², |q| (q = ω/ζ).

    w: true position error (m), m: the error the controller measured (m), z: funnel ζ (m),
    e: transformed true error; rmax, rmax_m: running maxima of |ω|/ζ and |m|/ζ.
    Returns (six sums, rmax, rmax_m, whether any |q| ≥ 1 (a funnel violation), whether any
    |ω| > μ∞ (not settled)); the sums run over the axes in order, as every kernel needs
    for equal bits.
    """
    w2s = 0.0
    was = 0.0
    e2s = 0.0
    eas = 0.0
    q2s = 0.0
    qas = 0.0
    viol = False
    bad = False
    for ax in range(3):
        if ax == 0:
            wt, wm, zz, et = w0, m0, z0, e0
        elif ax == 1:
            wt, wm, zz, et = w1, m1, z1, e1
        else:
            wt, wm, zz, et = w2, m2, z2, e2
        iz = 1.0 / zz  # as `transform` computes q (one division shared when inlined)
        q = wt * iz
        aq = abs(q)
        w2s += wt * wt
        was += abs(wt)
        e2s += et * et
        eas += abs(et)
        q2s += q * q
        qas += aq
        rmax = max(rmax, aq)
        rmax_m = max(rmax_m, abs(wm) * iz)
        viol = viol or aq >= 1.0
        bad = bad or abs(wt) > mu_inf
    return w2s, was, e2s, eas, q2s, qas, rmax, rmax_m, viol, bad
