"""The claims checklist: a verdict on each of the paper's §4 claims, from the results dict.

`evaluate_claims(results)` is a pure function of the dict `run_study` builds (and that is
written to results.json): it reads numbers, applies the rule stated in each claim's
`rule`, and returns the verdict with the numbers it used. Nothing here is typed in by
hand: change a number in the results and the verdict follows.

Verdicts: "holds", "partly", "does not hold".
"""

from typing import Any

HOLDS, PARTLY, FAILS = "holds", "partly", "does not hold"
#: a convergence time counts as faster (slower) when it is this share below (above) another
FASTER_BY = 0.05
VERDICTS = (HOLDS, PARTLY, FAILS)
ABLATIONS = ("no-rl", "no-ppc", "no-ppc-tuned")


def _mean(results: dict[str, Any], cond: str, cfg: str, key: str) -> float | None:
    return results["seeds"][cond]["stats"][cfg][key]["mean"]


def _share(results: dict[str, Any], cond: str, nopp: str, key: str, part: str) -> float:
    o = results["seeds"][cond]["ordering"][nopp][key]
    return o[part] / o["n"] if o["n"] else 0.0


def _n(results: dict[str, Any]) -> int:
    return int(results["seeds"]["clean"]["ordering"]["no-ppc"]["omega_whole.mse"]["n"])


def _lt(a: float | None, b: float | None) -> bool:
    return a is not None and b is not None and a < b


def _claim(
    cid: str,
    claim: str,
    source: str,
    rule: str,
    verdict: str,
    numbers: dict[str, Any],
    evidence: str,
) -> dict[str, Any]:
    assert verdict in VERDICTS
    return {
        "id": cid,
        "claim": claim,
        "source": source,
        "rule": rule,
        "verdict": verdict,
        "numbers": numbers,
        "evidence": evidence,
    }


def _fmt(x: float | None, spec: str = ".3g") -> str:
    return "n/a" if x is None else format(x, spec)


def bounds(results: dict[str, Any]) -> dict[str, Any]:
    nom = results["nominal"]["runs"]["ppc-rl"]
    num = {
        "nominal_max_ratio": nom["max_funnel_ratio"],
        "nominal_violations": nom["funnel_violations"],
        "n_seeds": _n(results),
    }
    for cond in ("clean", "disturbed"):
        st = results["seeds"][cond]["stats"]["ppc-rl"]
        num[f"{cond}_runs_with_violations"] = st["runs_with_violations"]
        num[f"{cond}_worst_ratio"] = st["max_funnel_ratio"]["max"]
        num[f"{cond}_violation_time_s"] = st["violation_time_s"]["mean"]
    nominal_ok = num["nominal_violations"] == 0 and _lt(num["nominal_max_ratio"], 1.0)
    seeds_ok = num["clean_runs_with_violations"] == 0 and num["disturbed_runs_with_violations"] == 0
    verdict = HOLDS if nominal_ok and seeds_ok else PARTLY if nominal_ok else FAILS

    def _when(cond: str) -> str:
        t = num[f"{cond}_violation_time_s"]
        return "" if t is None else f", first left on average at t = {_fmt(t)} s"

    ev = (
        f"PPC-RL worst |ω|/ζ {_fmt(num['nominal_max_ratio'])} in the nominal run "
        f"({num['nominal_violations']} violating samples); over {num['n_seeds']} seeded "
        f"starts the funnel was left in {num['clean_runs_with_violations']} clean runs "
        f"(worst ratio {_fmt(num['clean_worst_ratio'])}{_when('clean')}) and "
        f"{num['disturbed_runs_with_violations']} disturbed runs (worst "
        f"{_fmt(num['disturbed_worst_ratio'])}{_when('disturbed')})"
    )
    return _claim(
        "bounds",
        "Formation errors stay inside the prescribed bounds (PPC-RL)",
        "§4.2, Fig. 3; Conclusions",
        "holds: no violation in the nominal run nor in any seeded run (clean and "
        "disturbed); partly: the nominal run stays inside but some seeded run "
        "leaves the funnel; does not hold: the nominal run leaves it",
        verdict,
        num,
        ev,
    )


def no_ppc(results: dict[str, Any]) -> dict[str, Any]:
    c = "clean"
    num: dict[str, Any] = {
        "ppc_rl_mse": _mean(results, c, "ppc-rl", "mse"),
        "no_ppc_mse": _mean(results, c, "no-ppc", "mse"),
        "no_ppc_tuned_mse": _mean(results, c, "no-ppc-tuned", "mse"),
        "share_ppc_lt_noppc": _share(results, c, "no-ppc", "omega_whole.mse", "ppc_lt_noppc"),
        "ppc_rl_reversals": _mean(results, c, "ppc-rl", "err_reversals"),
        "no_ppc_reversals": _mean(results, c, "no-ppc", "err_reversals"),
        "ppc_rl_pitch_reversals": _mean(results, c, "ppc-rl", "pitch_reversals"),
        "no_ppc_pitch_reversals": _mean(results, c, "no-ppc", "pitch_reversals"),
        "disturbed_ppc_rl_steady_rmse": _mean(results, "disturbed", "ppc-rl", "steady_rmse"),
        "disturbed_no_ppc_steady_rmse": _mean(results, "disturbed", "no-ppc", "steady_rmse"),
        "disturbed_no_ppc_tuned_steady_rmse": _mean(
            results, "disturbed", "no-ppc-tuned", "steady_rmse"
        ),
    }
    larger = _lt(num["ppc_rl_mse"], num["no_ppc_mse"]) and num["share_ppc_lt_noppc"] >= 0.8
    more_osc = _lt(num["ppc_rl_reversals"], num["no_ppc_reversals"]) or _lt(
        num["ppc_rl_pitch_reversals"], num["no_ppc_pitch_reversals"]
    )
    tuned_beats = _lt(num["no_ppc_tuned_mse"], num["ppc_rl_mse"])
    num.update(larger=larger, oscillates_more=more_osc, tuned_no_ppc_beats_ppc_rl=tuned_beats)
    verdict = (
        HOLDS
        if larger and more_osc and not tuned_beats
        else FAILS
        if not larger and not more_osc
        else PARTLY
    )
    ev = (
        f"clean, mean over seeds: MSE {_fmt(num['no_ppc_mse'])} m² without PPC (same c) vs "
        f"{_fmt(num['ppc_rl_mse'])} m² with (PPC-RL smaller in "
        f"{num['share_ppc_lt_noppc']:.0%} of seeds); with c tuned No-PPC reaches "
        f"{_fmt(num['no_ppc_tuned_mse'])} m². Error slope reversals per axis "
        f"{_fmt(num['no_ppc_reversals'])} without PPC vs {_fmt(num['ppc_rl_reversals'])} "
        f"with; pitch-error reversals {_fmt(num['no_ppc_pitch_reversals'])} vs "
        f"{_fmt(num['ppc_rl_pitch_reversals'])}. Disturbed: steady RMSE "
        f"{_fmt(num['disturbed_no_ppc_steady_rmse'])} m (same c) and "
        f"{_fmt(num['disturbed_no_ppc_tuned_steady_rmse'])} m (tuned) without PPC vs "
        f"{_fmt(num['disturbed_ppc_rl_steady_rmse'])} m with"
    )
    return _claim(
        "no_ppc",
        "Without PPC the errors are larger and oscillate more",
        "§4.2 (Figs 3d, 4d), §4.4, Table 3",
        "holds: No-PPC (same c) has a larger mean MSE, PPC-RL is smaller in ≥ 80% "
        "of seeds, No-PPC reverses slope more often (position or pitch error), and "
        "a tuned No-PPC does not beat PPC-RL; does not hold: neither larger nor "
        "more oscillatory; partly: otherwise",
        verdict,
        num,
        ev,
    )


def no_rl(results: dict[str, Any]) -> dict[str, Any]:
    num: dict[str, Any] = {}
    per: dict[str, str] = {}
    for cond in ("clean", "disturbed"):
        a = _mean(results, cond, "ppc-rl", "mse")
        b = _mean(results, cond, "no-rl", "mse")
        share = _share(results, cond, "no-ppc", "omega_whole.mse", "ppc_lt_norl")
        num[f"{cond}_ppc_rl_mse"], num[f"{cond}_no_rl_mse"] = a, b
        num[f"{cond}_share_ppc_lt_norl"] = share
        num[f"{cond}_no_rl_over_ppc_rl"] = b / a if a and b is not None else None
        ratio = num[f"{cond}_no_rl_over_ppc_rl"]
        per[cond] = (
            HOLDS
            if ratio is not None and ratio >= 1.05 and share >= 0.8
            else PARTLY
            if (ratio is not None and ratio > 1.0) or share >= 0.5
            else FAILS
        )
    num["paper_no_rl_over_ppc_rl"] = (
        results["paper"]["table3"]["no-rl"]["mse"] / results["paper"]["table3"]["ppc-rl"]["mse"]
    )
    num["per_condition"] = per
    verdict = (
        HOLDS
        if all(v == HOLDS for v in per.values())
        else FAILS
        if all(v == FAILS for v in per.values())
        else PARTLY
    )
    ev = (
        "; ".join(
            f"{cond}: MSE {_fmt(num[f'{cond}_no_rl_mse'])} m² without RL vs "
            f"{_fmt(num[f'{cond}_ppc_rl_mse'])} m² with (ratio "
            f"{_fmt(num[f'{cond}_no_rl_over_ppc_rl'])}, PPC-RL smaller in "
            f"{num[f'{cond}_share_ppc_lt_norl']:.0%} of seeds)"
            for cond in ("clean", "disturbed")
        )
        + f"; the paper reports a ratio of {num['paper_no_rl_over_ppc_rl']:.3g}"
    )
    return _claim(
        "no_rl",
        "Without RL the accuracy drops",
        "§4.4, Table 3, Fig. 9b",
        "per condition (clean, disturbed): holds if No-RL's mean MSE is ≥ 1.05× "
        "PPC-RL's and PPC-RL is smaller in ≥ 80% of seeds; partly if No-RL's mean "
        "is larger at all or PPC-RL is smaller in ≥ 50% of seeds; overall holds if "
        "it holds in both, does not hold if it fails in both, partly otherwise",
        verdict,
        num,
        ev,
    )


def ordering(results: dict[str, Any]) -> dict[str, Any]:
    num: dict[str, Any] = {"n_seeds": _n(results)}
    for cond in ("clean", "disturbed"):
        for m in ("mse", "mae"):
            num[f"{cond}_{m}_share"] = _share(results, cond, "no-ppc", f"omega_whole.{m}", "holds")
    num["nominal_paper_order"] = results["nominal"]["match"]["candidates"]["omega_whole"][
        "paper_order_on_mse"
    ]
    both = {
        cond: min(num[f"{cond}_mse_share"], num[f"{cond}_mae_share"])
        for cond in ("clean", "disturbed")
    }
    verdict = (
        HOLDS
        if all(v >= 0.8 for v in both.values())
        else PARTLY
        if any(v >= 0.5 for v in both.values()) or num["nominal_paper_order"]
        else FAILS
    )
    ev = (
        f"PPC-RL < No-RL < No-PPC (same c) on raw-ω MSE / MAE in "
        f"{num['clean_mse_share']:.0%} / {num['clean_mae_share']:.0%} of {num['n_seeds']} "
        f"clean seeds and {num['disturbed_mse_share']:.0%} / "
        f"{num['disturbed_mae_share']:.0%} of disturbed seeds; nominal run in the paper's "
        f"order on MSE: {'yes' if num['nominal_paper_order'] else 'no'}"
    )
    return _claim(
        "ordering",
        "PPC-RL has the smallest MSE, RMSE and MAE: PPC-RL < No-RL < No-PPC",
        "§4.4, Table 3",
        "holds: the order holds on MSE and MAE in ≥ 80% of seeds in both "
        "conditions; partly: in ≥ 50% in one condition, or in the nominal run; "
        "does not hold: otherwise",
        verdict,
        num,
        ev,
    )


def magnitudes(results: dict[str, Any]) -> dict[str, Any]:
    sets = {
        "nominal": results["nominal"]["match"],
        "clean_seeds": results["seeds"]["clean"]["match"],
        "disturbed_seeds": results["seeds"]["disturbed"]["match"],
    }
    num: dict[str, Any] = {}
    for k, m in sets.items():
        num[f"{k}_matching"] = list(m["matching"])
        num[f"{k}_closest"] = m["closest"]
        num[f"{k}_closest_factor"] = (
            m["candidates"][m["closest"]]["worst_factor"] if m["closest"] else None
        )
        num[f"{k}_closest_in_paper_order"] = bool(
            m["closest"] and m["candidates"][m["closest"]]["paper_order_on_mse"]
        )
    num["match_factor"] = sets["nominal"]["match_factor"]
    any_match = any(num[f"{k}_matching"] for k in sets)
    # partly only where the closest definition is within ×10 on every entry AND puts the
    # three controllers in the paper's order: nearness alone, on the best of six
    # definitions chosen after the fact, is not a partial reproduction
    near = any(
        f is not None and f <= 10.0 and num[f"{k}_closest_in_paper_order"]
        for k, f in ((k, num[f"{k}_closest_factor"]) for k in sets)
    )
    verdict = HOLDS if any_match else PARTLY if near else FAILS
    ev = (
        "; ".join(
            f"{k.replace('_', ' ')}: closest candidate {num[f'{k}_closest']} (worst entry off by "
            f"×{_fmt(num[f'{k}_closest_factor'])})"
            for k in sets
        )
        + f"; a match needs every entry within ×{num['match_factor']:g}"
    )
    t3 = results["paper"]["table3"]
    mses = " / ".join(f"{t3[c]['mse']:g}" for c in ("ppc-rl", "no-ppc", "no-rl"))
    return _claim(
        "magnitudes",
        f"Table 3's magnitudes (MSE {mses})",
        "Table 3",
        "holds: some candidate (raw ω, e or ω/ζ; whole run or steady window) puts all "
        "nine entries within the match factor of the paper's; partly: the closest "
        "is within ×10 on every entry and orders the controllers as the paper does on "
        "MSE; does not hold: otherwise",
        verdict,
        num,
        ev,
    )


def weights(results: dict[str, Any]) -> dict[str, Any]:
    lr = results["nominal"]["learning"]
    num = {
        "actor_final_over_initial_max": _max(lr["actor_ratio"]),
        "critic_final_over_initial_max": _max(lr["critic_ratio"]),
        "actor_output_final_over_peak_max": _max(lr["actor_out_final_over_peak"]),
    }
    a, c = num["actor_final_over_initial_max"], num["critic_final_over_initial_max"]
    small = a is not None and c is not None and a <= 0.1 and c <= 0.1
    down = a is not None and c is not None and a < 1.0 and c < 1.0
    verdict = HOLDS if small else PARTLY if down else FAILS
    ev = (
        f"final over initial weight norm ‖χ̂‖: actor ≤ {_fmt(a)}, critic ≤ {_fmt(c)} "
        f"(worst UAV); the actor output ‖χ̂_aᵀφ‖ ends at "
        f"{_fmt(num['actor_output_final_over_peak_max'])} of its peak — the weights decay "
        f"only along φ(e), the rest of each 7×3 matrix never moves"
    )
    return _claim(
        "weights",
        "Actor and critic weights converge to small values",
        "§4.2, Fig. 5; §4.3, Fig. 8",
        "holds: every UAV's final ‖χ̂_a‖ and ‖χ̂_c‖ are ≤ 10% of their initial "
        "values; partly: they decrease; does not hold: they do not decrease",
        verdict,
        num,
        ev,
    )


def _max(xs: list[float | None]) -> float | None:
    vals = [x for x in xs if x is not None]
    return max(vals) if vals else None


def costs(results: dict[str, Any]) -> dict[str, Any]:
    lr = results["nominal"]["learning"]
    num = {
        "final_over_initial_max": _max(lr["cost_ratio"]),
        "largest_rise_over_initial": _max(lr["cost_max_rise"]),
        "nonincreasing_share_min": min(lr["cost_nonincreasing"]),
    }
    r, rise = num["final_over_initial_max"], num["largest_rise_over_initial"]
    verdict = (
        HOLDS
        if r is not None and rise is not None and r <= 0.01 and rise <= 0.1
        else PARTLY
        if r is not None and r < 1.0
        else FAILS
    )
    ev = (
        f"V = eᵀe + UᵀU ends at ≤ {_fmt(r)} of V(0) for every UAV; its largest rise above "
        f"the running minimum is {_fmt(rise)} of V(0); V does not increase on "
        f"≥ {num['nonincreasing_share_min']:.1%} of steps"
    )
    return _claim(
        "costs",
        "The costs V_i decrease",
        "§4.2, Fig. 6",
        "holds: V(end) ≤ 1% of V(0) and no rise above its running minimum larger "
        "than 10% of V(0), for every UAV; partly: V(end) < V(0); does not hold: "
        "otherwise",
        verdict,
        num,
        ev,
    )


def _case(results: dict[str, Any], name: str) -> dict[str, Any]:
    for c in results["table2"]["cases"]:
        if c["case"] == name:
            return c
    raise KeyError(name)


def gains(results: dict[str, Any]) -> dict[str, Any]:
    cases = {n: _case(results, n) for n in ("nominal", "low-kc", "high-kc", "high-ka")}
    conv = {n: c["nominal"]["convergence_time_s"] for n, c in cases.items()}
    rev = {n: c["nominal"]["reversals"] for n, c in cases.items()}
    ovs = {n: c["nominal"]["weight_overshoot"] for n, c in cases.items()}
    seed_conv = {n: c["seeds"]["convergence_time_s"]["mean"] for n, c in cases.items()}
    base = conv["nominal"]
    # faster / slower by at least FASTER_BY of the nominal time (3.70 s against 3.72 s is
    # no difference)
    faster = {
        n: _lt(conv[n], None if base is None else (1 - FASTER_BY) * base)
        for n in ("high-kc", "high-ka")
    }
    slower_low = _lt(None if base is None else (1 + FASTER_BY) * base, conv["low-kc"])
    more = {
        n: rev[n] > rev["nominal"] or ovs[n] > 1.1 * ovs["nominal"] for n in ("high-kc", "high-ka")
    }
    num = {
        "convergence_time_s": conv,
        "reversals": rev,
        "weight_overshoot": ovs,
        "seed_mean_convergence_time_s": seed_conv,
        "faster": faster,
        "low_kc_slower": slower_low,
        "more_oscillation": more,
    }
    fast_ok = all(faster.values()) and slower_low
    osc_ok = all(more.values())
    verdict = (
        HOLDS
        if fast_ok and osc_ok
        else FAILS
        if not any(faster.values()) and not any(more.values())
        else PARTLY
    )
    ev = (
        "nominal runs, convergence of ‖χ̂_aᵀφ‖: "
        + ", ".join(f"{n} {_fmt(conv[n])} s" for n in cases)
        + "; reversals: "
        + ", ".join(f"{n} {_fmt(rev[n])}" for n in cases)
        + "; weight overshoot: "
        + ", ".join(f"{n} {ovs[n]:.1%}" for n in cases)
        + "; mean over seeds: "
        + ", ".join(f"{n} {_fmt(seed_conv[n])} s" for n in cases)
    )
    return _claim(
        "gains",
        "Larger learning gains converge faster, with more oscillation",
        "§4.3, Table 2, Fig. 8",
        "holds: raising k_c or k_a shortens the convergence time by ≥ 5%, lowering k_c "
        "lengthens it by ≥ 5%, and both raised cases reverse more often or overshoot > 10% "
        "more than nominal; does not hold: neither raised case is faster nor more "
        "oscillatory; partly: otherwise (nominal runs)",
        verdict,
        num,
        ev,
    )


def stable(results: dict[str, Any]) -> dict[str, Any]:
    rows = results["table2"]["cases"]
    violating: list[str] = [c["case"] for c in rows if not c["meets_condition_24"]]
    num = {
        "diverged": sum(int(c["nominal"]["diverged"]) + c["seeds"]["diverged_runs"] for c in rows),
        "not_converged": sum(c["seeds"]["error_not_converged"] for c in rows),
        "runs_with_violations": sum(
            c["seeds"]["runs_with_violations"] + int(c["nominal"]["funnel_violations"] > 0)
            for c in rows
        ),
        "runs": sum(
            1
            + c["seeds"]["convergence_time_s"]["n"]
            + c["seeds"]["convergence_time_s"]["n_missing"]
            for c in rows
        ),
        "violating_24": violating,
    }
    verdict = FAILS if num["diverged"] else PARTLY if num["not_converged"] else HOLDS
    ev = (
        f"{num['runs']} runs over the four gain cases ({', '.join(violating)} "
        f"break condition (24)): {num['diverged']} diverged, {num['not_converged']} did "
        f"not bring every error within μ∞, {num['runs_with_violations']} left the funnel "
        f"at some time"
    )
    return _claim(
        "stable",
        "All tested learning-gain cases remain stable",
        "§4.3, Table 2",
        "holds: no run diverges and every run's error ends within μ∞; partly: none "
        "diverges but some error does not settle; does not hold: a run diverges",
        verdict,
        num,
        ev,
    )


def energy(results: dict[str, Any]) -> dict[str, Any]:
    e = {n: _mean(results, "clean", n, "control_energy") for n in ("ppc-rl", *ABLATIONS)}
    ed = {n: _mean(results, "disturbed", n, "control_energy") for n in ("ppc-rl", *ABLATIONS)}
    lower = [n for n in ABLATIONS if _lt(e["ppc-rl"], e[n])]
    num = {"clean_control_energy": e, "disturbed_control_energy": ed, "ppc_rl_lower_than": lower}
    verdict = HOLDS if len(lower) == len(ABLATIONS) else PARTLY if lower else FAILS
    ev = (
        "mean Σ∫UᵀU dt (m²/s), clean: "
        + ", ".join(f"{n} {_fmt(v)}" for n, v in e.items())
        + "; disturbed: "
        + ", ".join(f"{n} {_fmt(v)}" for n, v in ed.items())
    )
    return _claim(
        "energy",
        "The method is energy-efficient (control energy)",
        "Abstract, Conclusions",
        "holds: PPC-RL's mean control energy (clean seeds) is below No-RL's and both "
        "No-PPC variants'; partly: below some; does not hold: below none",
        verdict,
        num,
        ev,
    )


def literal(results: dict[str, Any]) -> dict[str, Any]:
    r = results["nominal"]["runs"]["literal"]
    mu_inf = results["plan"].get("mu_inf", 0.2)
    st = results["seeds"]["clean"]["stats"]["literal"]
    num = {
        "steady_rmse": r["steady_rmse"],
        "initial_rms": r["initial_rms"],
        "max_funnel_ratio": r["max_funnel_ratio"],
        "mu_inf": mu_inf,
        "seed_runs_not_converged": st["runs_not_converged"],
        "seed_steady_rmse_mean": st["steady_rmse"]["mean"],
    }
    s, i = r["steady_rmse"], r["initial_rms"]
    verdict = (
        HOLDS
        if s is not None and s <= mu_inf and r["funnel_violations"] == 0
        else PARTLY
        if s is not None and i and s <= 0.5 * i
        else FAILS
    )
    ev = (
        f"law (22) as printed (plus a leader feed-forward): steady RMSE {_fmt(s)} m from an "
        f"initial RMS error of {_fmt(i)} m (μ∞ = {mu_inf:g} m), worst |ω|/ζ "
        f"{_fmt(r['max_funnel_ratio'])}; {num['seed_runs_not_converged']} of the seeded "
        f"runs never settle (mean steady RMSE {_fmt(num['seed_steady_rmse_mean'])} m)"
    )
    return _claim(
        "literal",
        "The printed law (22) regulates the formation position",
        "§3, eq. (22)",
        "holds: the literal law's steady RMSE ≤ μ∞ with no funnel violation; "
        "partly: it at least halves the initial RMS error; does not hold: otherwise",
        verdict,
        num,
        ev,
    )


#: "near-optimal": the median formation gap to J* over the seeds at most this (%)
NEAR_OPTIMAL_PERCENT = 10.0


def optimal(results: dict[str, Any]) -> dict[str, Any]:
    opt = results["optimality"]
    num: dict[str, Any] = {"near_optimal_percent": NEAR_OPTIMAL_PERCENT}
    near = []
    for cond in ("clean", "disturbed"):
        sm = opt[cond]["summary"]
        num[f"{cond}_median_gap_ppc_rl"] = sm["gap_percent"]["ppc-rl"]["median"]
        num[f"{cond}_median_gap_no_rl"] = sm["gap_percent"]["no-rl"]["median"]
        num[f"{cond}_ppc_rl_nearer"] = sm["ppc_rl_nearer_than_no_rl"]
        num[f"{cond}_n"] = sm["n"]
        near.append(num[f"{cond}_median_gap_ppc_rl"] <= NEAR_OPTIMAL_PERCENT)
    num["paper_gap_ppc_rl"] = opt["paper"]["formation_gap_percent"]["ppc-rl"]
    num["paper_gap_no_rl"] = opt["paper"]["formation_gap_percent"]["no-rl"]
    peer = opt.get("mpc")
    if peer is not None:  # the receding-horizon peer on the same J*
        for cond in ("clean", "disturbed"):
            num[f"{cond}_median_gap_mpc"] = peer[cond]["summary"]["mpc"]["gap_percent"]
            num[f"{cond}_mpc_n"] = peer[cond]["summary"]["n"]
            num[f"{cond}_mpc_nearer"] = peer[cond]["summary"]["mpc_nearer"]
    verdict = HOLDS if all(near) else PARTLY if any(near) else FAILS
    return _claim(
        "optimal",
        "The actor–critic gives optimal (near-optimal) control of the cost V = eᵀe + UᵀU",
        "title, abstract, §3",
        f"holds if PPC-RL's median gap to the optimum J* (IPOPT, the engine's model and "
        f"cost) over the seeds is ≤ {NEAR_OPTIMAL_PERCENT:g}% clean and disturbed; partly if "
        "in one; the learner is judged against No-RL on the same J*",
        verdict,
        num,
        f"PPC-RL is {_fmt(num['clean_median_gap_ppc_rl'])}% above J* clean and "
        f"{_fmt(num['disturbed_median_gap_ppc_rl'])}% disturbed (medians over "
        f"{num['clean_n']} seeds; {_fmt(num['paper_gap_ppc_rl'])}% on the paper scenario); "
        f"No-RL, without the learning term, {_fmt(num['clean_median_gap_no_rl'])}% and "
        f"{_fmt(num['disturbed_median_gap_no_rl'])}%; PPC-RL is nearer the optimum than "
        f"No-RL in {num['clean_ppc_rl_nearer']} of {num['clean_n']} clean and "
        f"{num['disturbed_ppc_rl_nearer']} of {num['disturbed_n']} disturbed seeds"
        + (
            f"; the receding-horizon MPC peer is {_fmt(num['clean_median_gap_mpc'])}% above "
            f"J* clean and {_fmt(num['disturbed_median_gap_mpc'])}% disturbed (medians over "
            f"the paper scenario and {num['clean_mpc_n'] - 1} seeds; nearer J* than PPC-RL "
            f"in {num['clean_mpc_nearer']} of {num['clean_mpc_n']} clean and "
            f"{num['disturbed_mpc_nearer']} of {num['disturbed_mpc_n']} disturbed runs)"
            if peer is not None
            else ""
        ),
    )


CHECKS = (
    bounds,
    no_ppc,
    no_rl,
    ordering,
    magnitudes,
    weights,
    costs,
    gains,
    stable,
    energy,
    literal,
    optimal,
)


def evaluate_claims(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Every claim with its verdict, rule and numbers (see the module docstring)."""
    return [check(results) for check in CHECKS]
