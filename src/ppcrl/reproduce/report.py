"""report.md and report.html from the results dict alone (every number shown is in it).

The report is built as a list of blocks (heading, paragraph, list, table, figure) and
rendered twice: Markdown with figure links, and standalone HTML with the figures inlined
as base64 PNG.
"""

import base64
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ppcrl.reproduce.measures import CANDIDATES


@dataclass
class Block:
    kind: str  # h1 h2 h3 p ul table fig
    text: str = ""
    items: list[str] | None = None
    header: list[str] | None = None
    rows: list[list[str]] | None = None
    path: str = ""  # fig: relative path


def printed(x: Any) -> str:
    """A value of the paper exactly as printed there (no rounding): 0.031613, 11.7."""
    return "–" if x is None else repr(float(x)) if isinstance(x, float) else str(x)


def g(x: Any, digits: int = 4) -> str:
    """A number for display: `digits` significant digits; '–' for None."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def pm(st: dict[str, Any], digits: int = 4) -> str:
    """mean ± std of a stats dict."""
    if st["mean"] is None:
        return "–"
    return f"{g(st['mean'], digits)} ± {g(st['std'], 2)}"


def _cfg_label(results: dict[str, Any], name: str) -> str:
    return results["configs"][name]["label"]


def _verdicts(results: dict[str, Any]) -> list[Block]:
    rows = [
        [c["claim"], c["source"], f"**{c['verdict']}**", c["evidence"]] for c in results["claims"]
    ]
    counts = {
        v: sum(c["verdict"] == v for c in results["claims"])
        for v in ("holds", "partly", "does not hold")
    }
    return [
        Block("h2", "Claims checklist"),
        Block(
            "p",
            f"Each verdict is computed from the measurements by the rule listed under "
            f"'How the verdicts are decided'. Of {len(results['claims'])} claims: "
            f"{counts['holds']} hold, {counts['partly']} hold partly, "
            f"{counts['does not hold']} "
            f"{'does' if counts['does not hold'] == 1 else 'do'} not hold.",
        ),
        Block("table", header=["Claim", "Paper", "Verdict", "Numbers"], rows=rows),
    ]


def _word(a: float | None, b: float | None, lt: str, ge: str) -> str:
    """`lt` if a < b else `ge` ('?' when a number is missing)."""
    if a is None or b is None:
        return "?"
    return lt if a < b else ge


def _findings(results: dict[str, Any]) -> list[Block]:
    """Main findings in prose; every number and every comparison word follows the results."""
    cl, di = results["seeds"]["clean"]["stats"], results["seeds"]["disturbed"]["stats"]
    n = results["plan"]["n_seeds"]
    lr = results["nominal"]["learning"]
    m = {k: (cl[k]["mse"]["mean"], di[k]["mse"]["mean"]) for k in cl}
    v_ppc, v_norl = cl["ppc-rl"]["runs_with_violations"], cl["no-rl"]["runs_with_violations"]
    actor_left = max((x for x in lr["actor_ratio"] if x is not None), default=None)
    first = (
        f"Clean runs (the paper's setting): No-RL is "
        f"{_word(m['no-rl'][0], m['ppc-rl'][0], 'more', 'less or equally')} accurate "
        f"than PPC-RL (MSE {pm(cl['no-rl']['mse'], 3)} vs {pm(cl['ppc-rl']['mse'], 3)} m²"
        f", convergence {g(cl['no-rl']['convergence_time_s']['mean'], 3)} vs "
        f"{g(cl['ppc-rl']['convergence_time_s']['mean'], 3)} s) and leaves the funnel in "
        f"{v_norl}/{n} runs against {v_ppc}/{n} for PPC-RL (worst |ω|/ζ "
        f"{g(cl['ppc-rl']['max_funnel_ratio']['max'], 3)})."
    )
    if v_ppc > v_norl and actor_left is not None and actor_left > 0.1:
        first += (
            f" PPC-RL's violations come late (mean t = "
            f"{g(cl['ppc-rl']['violation_time_s']['mean'], 3)} s), when ζ is near μ∞. "
            f"A likely cause (seen in single runs): the actor weights keep their "
            f"components orthogonal to φ, which never decay (final ‖χ̂_a‖ up to "
            f"{g(actor_left, 2)} of the initial); through φ(e) they act as extra "
            f"feedback on e, amplified by ν ≈ 2/ζ as the funnel tightens, and e grows "
            f"in an oscillation until it leaves the funnel."
        )
    dis = (
        f"Under disturbance: steady RMSE {g(di['ppc-rl']['steady_rmse']['mean'], 3)} m "
        f"with PPC-RL and {g(di['no-rl']['steady_rmse']['mean'], 3)} m with No-RL, against "
        f"{g(di['no-ppc']['steady_rmse']['mean'], 3)} m (same c) and "
        f"{g(di['no-ppc-tuned']['steady_rmse']['mean'], 3)} m (tuned c) without PPC; RL "
        f"{_word(m['ppc-rl'][1], m['no-rl'][1], 'helps', 'does not help')} here (MSE "
        f"{g(m['ppc-rl'][1], 3)} vs {g(m['no-rl'][1], 3)} m² for No-RL)."
    )
    tuned = (
        f"Without PPC at the same c the mean MSE is {g(m['no-ppc'][0], 3)} m² (clean); "
        f"with c tuned on the same cost No-PPC "
        f"{_word(m['no-ppc-tuned'][0], m['ppc-rl'][0], 'beats', 'does not beat')} "
        f"PPC-RL in clean runs (MSE {g(m['no-ppc-tuned'][0], 3)} m², J "
        f"{g(cl['no-ppc-tuned']['cost_J']['mean'], 3)} vs "
        f"{g(cl['ppc-rl']['cost_J']['mean'], 3)}; ω reversals "
        f"{g(cl['no-ppc-tuned']['err_reversals']['mean'], 3)} vs "
        f"{g(cl['ppc-rl']['err_reversals']['mean'], 3)})."
    )
    laws = ("ppc-rl", "no-rl", "no-ppc", "no-ppc-tuned")
    energies = {k: cl[k]["control_energy"]["mean"] for k in laws}
    known = sorted((v, k) for k, v in energies.items() if v is not None)
    order = [k for _, k in known]
    place = (
        "the highest"
        if order and order[-1] == "ppc-rl"
        else "the lowest"
        if order and order[0] == "ppc-rl"
        else "neither the lowest nor the highest"
    )
    energy = (
        f"Control energy (clean): PPC-RL's is {place} of the position-level laws ("
        + ", ".join(f"{results['configs'][k]['label']} {g(v, 3)}" for v, k in known)
        + " m²/s)."
    )
    t3 = results["nominal"]["match"]
    best = t3["candidates"][t3["closest"]] if t3["closest"] else None
    mag = (
        ("Candidates matching Table 3's magnitudes: " + ", ".join(t3["matching"]) + ".")
        if t3["matching"]
        else "No candidate error statistic reproduces Table 3's "
        "magnitudes"
        + (
            f"; the closest (nominal run) is {best['description']}, off by up "
            f"to ×{g(best['worst_factor'], 3)}."
            if best
            else "."
        )
    )
    return [Block("h2", "Main findings"), Block("ul", items=[first, dis, tuned, energy, mag])]


def _table3(results: dict[str, Any]) -> list[Block]:
    nom = results["nominal"]["runs"]
    paper = results["paper"]["table3"]
    names = list(results["configs"])
    rows = []
    for n in names:
        cand = nom[n]["candidates"]["omega_whole"]
        p = paper.get("no-ppc" if n == "no-ppc-tuned" else n)
        rows.append(
            [
                _cfg_label(results, n),
                g(results["configs"][n]["c"]),
                g(cand["mse"]),
                g(cand["rmse"]),
                g(cand["mae"]),
                printed(p["mse"]) if p and n != "no-ppc-tuned" else "–",
                printed(p["rmse"]) if p and n != "no-ppc-tuned" else "–",
                printed(p["mae"]) if p and n != "no-ppc-tuned" else "–",
            ]
        )
    out = [
        Block("h2", "Table 3: ablation (nominal run)"),
        Block(
            "p",
            "The paper's §4.1 scenario with its initial-error pattern scaled into the "
            "funnel (one run per configuration). Raw position error ω (m) over the "
            "whole run beside the paper's values:",
        ),
        Block(
            "table",
            header=[
                "Configuration",
                "c",
                "MSE (m²)",
                "RMSE (m)",
                "MAE (m)",
                "paper MSE",
                "paper RMSE",
                "paper MAE",
            ],
            rows=rows,
        ),
        Block(
            "p",
            "The paper does not say which error or window its numbers use. Every "
            "candidate, per configuration (MSE, RMSE, MAE in the candidate's units):",
        ),
    ]
    crow = []
    for key, _, _, desc in CANDIDATES:
        for n in names:
            v = nom[n]["candidates"][key]
            crow.append([desc, _cfg_label(results, n), g(v["mse"]), g(v["rmse"]), g(v["mae"])])
    out.append(
        Block("table", header=["Candidate", "Configuration", "MSE", "RMSE", "MAE"], rows=crow)
    )
    out.append(Block("h3", "Which candidate matches the paper's magnitudes?"))
    mrows = []
    for label, m in (
        ("nominal run", results["nominal"]["match"]),
        ("clean seeds (mean)", results["seeds"]["clean"]["match"]),
        ("disturbed seeds (mean)", results["seeds"]["disturbed"]["match"]),
    ):
        for key, _, _, desc in CANDIDATES:
            c = m["candidates"][key]
            mrows.append(
                [label, desc, g(c["worst_factor"], 3), g(c["matches"]), g(c["paper_order_on_mse"])]
            )
    mf = results["nominal"]["match"]["match_factor"]
    out.append(
        Block(
            "p",
            f"Worst factor: the largest ratio (either way) between a measured "
            f"entry and the paper's, over the nine entries (MSE, RMSE, MAE × "
            f"PPC-RL, No-PPC with the same c, No-RL); a candidate matches when "
            f"it is at most {g(mf)}. '–' means some entry is exactly zero "
            f"(the clean runs converge to machine precision).",
        )
    )
    out.append(
        Block(
            "table",
            header=["Data", "Candidate", "worst factor", "matches", "paper's order on MSE"],
            rows=mrows,
        )
    )
    orow = []
    for n in names:
        r = nom[n]
        orow.append(
            [
                _cfg_label(results, n),
                g(r["control_energy"]),
                g(r["cost_J"]),
                g(r["max_funnel_ratio"]),
                g(r["funnel_violations"]),
                g(r["min_separation_m"]),
                g(r["convergence_time_s"]),
                g(r["err_reversals"]),
                g(r["pitch_reversals"]),
            ]
        )
    out.append(Block("h3", "Other measures (nominal run)"))
    out.append(
        Block(
            "table",
            header=[
                "Configuration",
                "control energy (m²/s)",
                "J",
                "worst |ω|/ζ",
                "violating samples",
                "min separation (m)",
                "convergence (s)",
                "ω reversals",
                "Δθ reversals",
            ],
            rows=orow,
        )
    )
    return out


STAT_COLS = [
    ("mse", "MSE (m²)"),
    ("rmse", "RMSE (m)"),
    ("mae", "MAE (m)"),
    ("steady_rmse", "steady RMSE (m)"),
    ("max_funnel_ratio", "worst |ω|/ζ"),
    ("control_energy", "energy (m²/s)"),
    ("cost_J", "J"),
    ("convergence_time_s", "convergence (s)"),
    ("min_separation_m", "min sep. (m)"),
    ("err_reversals", "ω reversals"),
    ("pitch_reversals", "Δθ reversals"),
]


def _seeds(results: dict[str, Any]) -> list[Block]:
    plan = results["plan"]
    out = [
        Block("h2", f"Fair comparison over {plan['n_seeds']} seeded initial conditions"),
        Block(
            "p",
            f"Each configuration is run from the same {plan['n_seeds']} initial "
            f"conditions, every error component drawn uniformly within ±"
            f"{g(plan['initial_error_fraction'])}·μ₀ (seeds "
            f"{plan['seeds'][0]}–{plan['seeds'][-1]}, numpy default_rng(seed)). "
            f"Mean ± standard deviation over the seeds. 'Clean' is the paper's "
            f"setting (no disturbance); 'disturbed' adds the overrides "
            f"{_overrides(plan['disturbed_overrides'])}. No-PPC is run with the "
            f"same c as PPC-RL (c = {g(results['configs']['no-ppc']['c'])}) and "
            f"with c tuned by the sweep below (c = "
            f"{g(results['configs']['no-ppc-tuned']['c'])}).",
        ),
    ]
    for cond in ("clean", "disturbed"):
        st = results["seeds"][cond]["stats"]
        rows = []
        for n in results["configs"]:
            s = st[n]
            rows.append(
                [
                    _cfg_label(results, n),
                    *(pm(s[k], 3) for k, _ in STAT_COLS),
                    f"{s['runs_with_violations']}/{s['mse']['n'] + s['mse']['n_missing']}",
                    g(s["max_funnel_ratio"]["max"], 3),
                ]
            )
        out.append(Block("h3", f"{cond.capitalize()}"))
        out.append(
            Block(
                "table",
                header=[
                    "Configuration",
                    *(h for _, h in STAT_COLS),
                    "runs leaving the funnel",
                    "worst |ω|/ζ (max)",
                ],
                rows=rows,
            )
        )
    out.append(Block("h3", "How often does PPC-RL < No-RL < No-PPC hold?"))
    rows = []
    for cond in ("clean", "disturbed"):
        o1 = results["seeds"][cond]["ordering"]["no-ppc"]
        o2 = results["seeds"][cond]["ordering"]["no-ppc-tuned"]
        for key, _, _, desc in CANDIDATES:
            for m in ("mse", "mae"):
                a, b = o1[f"{key}.{m}"], o2[f"{key}.{m}"]
                rows.append(
                    [
                        cond,
                        f"{desc}, {m.upper()}",
                        f"{a['holds']}/{a['n']}",
                        f"{b['holds']}/{b['n']}",
                        f"{a['ppc_lt_norl']}/{a['n']}",
                        f"{a['ppc_lt_noppc']}/{a['n']}",
                        f"{b['ppc_lt_noppc']}/{b['n']}",
                    ]
                )
    out.append(
        Block(
            "table",
            header=[
                "Condition",
                "Statistic",
                "order holds (same c)",
                "order holds (tuned c)",
                "PPC-RL < No-RL",
                "PPC-RL < No-PPC (same c)",
                "PPC-RL < No-PPC (tuned)",
            ],
            rows=rows,
        )
    )
    tun = results["tuning"]
    rows = []
    for a, b in zip(tun["grid"]["no-ppc"], tun["grid"]["ppc-rl"], strict=True):
        rows.append(
            [
                g(a["c"]),
                g(a["cost_J"]),
                g(a["mse"]),
                g(a["control_energy"]),
                g(a["violating_runs"]),
                g(b["cost_J"]),
                g(b["mse"]),
                g(b["control_energy"]),
                g(b["violating_runs"]),
            ]
        )
    out += [
        Block("h3", "Tuning c by a sweep on the same cost"),
        Block(
            "p",
            f"Objective: {tun['objective']} ({len(plan['tune_seeds'])} tuning "
            f"seeds {plan['tune_seeds'][0]}–{plan['tune_seeds'][-1]}, disjoint "
            f"from the evaluation seeds), clean. Best c: No-PPC "
            f"{g(tun['best_c']['no-ppc'])}, PPC-RL {g(tun['best_c']['ppc-rl'])} "
            f"(the comparison keeps PPC-RL at the nominal c = "
            f"{g(results['configs']['ppc-rl']['c'])}).",
        ),
        Block(
            "table",
            header=[
                "c",
                "No-PPC J",
                "No-PPC MSE",
                "No-PPC energy",
                "No-PPC runs leaving funnel",
                "PPC-RL J",
                "PPC-RL MSE",
                "PPC-RL energy",
                "PPC-RL runs leaving funnel",
            ],
            rows=rows,
        ),
    ]
    return out


def _overrides(ov: dict[str, Any]) -> str:
    return ", ".join(f"`{k} = {v}`" for k, v in ov.items())


def _table2(results: dict[str, Any]) -> list[Block]:
    t2 = results["table2"]
    rows = []
    for c in t2["cases"]:
        s = c["seeds"]
        n = s["convergence_time_s"]["n"] + s["convergence_time_s"]["n_missing"]
        rows.append(
            [
                g(c["k_c"]),
                g(c["k_a"]),
                "meets" if c["meets_condition_24"] else "**violates**",
                printed(c["paper_convergence_time_s"]),
                g(c["nominal"]["convergence_time_s"]),
                pm(s["convergence_time_s"], 3),
                c["paper_oscillation"],
                c["oscillation_level"],
                g(c["nominal"]["reversals"]),
                f"{c['nominal']['weight_overshoot']:.1%}",
                pm(s["reversals"], 3),
                f"{s['runs_with_violations']}/{n}",
                g(c["nominal"]["rmse"]),
            ]
        )
    d = t2["definitions"]
    return [
        Block("h2", "Table 2: learning-gain sensitivity"),
        Block(
            "p",
            "PPC-RL with the four (k_c, k_a) cases, nominal run and over the seeds "
            "(clean). Cases that break the paper's gain condition (24), k_a > 1/2 and "
            "k_a > k_c > k_a/2, run with `controller.allow_gain_violation = true`.",
        ),
        Block(
            "ul",
            items=[
                f"Convergence time: {d['convergence_time']}.",
                f"Reversals: {d['reversals']}.",
                f"Weight overshoot: {d['weight_overshoot']}.",
                f"Oscillation level: {d['oscillation_level']}.",
            ],
        ),
        Block(
            "table",
            header=[
                "k_c",
                "k_a",
                "(24)",
                "paper conv. (s)",
                "conv. (s)",
                "conv. over seeds (s)",
                "paper oscillation",
                "level",
                "reversals",
                "weight overshoot",
                "reversals over seeds",
                "seeds leaving funnel",
                "RMSE (m)",
            ],
            rows=rows,
        ),
    ]


FIGURES = [
    ("fig3_position_errors.png", "Fig. 3: position errors of PPC-RL in their funnels"),
    ("fig3d_z_error_no_ppc.png", "Fig. 3d: z error without PPC (same and tuned c)"),
    ("fig4_attitude_errors.png", "Fig. 4: speed, course and pitch errors of PPC-RL"),
    ("fig4d_pitch_error_no_ppc.png", "Fig. 4d: pitch error without PPC, and with"),
    ("fig5_weights.png", "Fig. 5: actor and critic weights (PPC-RL)"),
    ("fig6_costs.png", "Fig. 6: costs V_1–V_4 (PPC-RL)"),
    ("fig7_adaptive.png", "Fig. 7: adaptive laws Ψ̂_1–Ψ̂_4 (PPC-RL)"),
    ("fig8_actor_weights_gains.png", "Fig. 8: actor weights for the four gain cases"),
    ("fig9_ablation.png", "Fig. 9: ablation curves"),
]


def _topology(results: dict[str, Any]) -> list[Block]:
    """The report's section: each controller with Fig. 1's graph beside leader-to-all."""
    topo = results["topology"]
    lead = results["nominal"]["runs"]
    edges = ", ".join(f"{a}→{b}" for a, b in topo["edges"])
    header = [
        "controller",
        "information",
        "RMSE (m)",
        "worst |ω|/ζ (true)",
        "worst ratio the controller saw",
        "violating samples",
        "energy (m²/s)",
        "convergence (s)",
    ]
    rows = []
    for name, r in topo["runs"].items():
        base = name.removesuffix("-estimate")
        label = results["configs"][base]["label"]
        if base == name:
            lr = lead[base]
            rows.append(
                [
                    label,
                    "leader (the paper's)",
                    g(lr["rmse"]),
                    g(lr["max_funnel_ratio"], 3),
                    "= true",
                    g(lr["funnel_violations"]),
                    g(lr["control_energy"]),
                    g(lr["convergence_time_s"], 3),
                ]
            )
        rows.append(
            [
                label,
                f"neighbours, {topo['velocity'][name]} velocity",
                g(r["rmse"]),
                g(r["max_funnel_ratio"], 3),
                g(r["max_funnel_ratio_measured"], 3),
                g(r["funnel_violations"]),
                g(r["control_energy"]),
                g(r["convergence_time_s"], 3),
            ]
        )
    own, est, ld = topo["runs"]["ppc-rl"], topo["runs"]["ppc-rl-estimate"], lead["ppc-rl"]

    def held(x: float | None) -> str:
        return "holds" if x is not None and x < 1 else "leaves"

    text = (
        f"With the graph (edges {edges}; 0 the leader) and neighbours' own velocities, "
        f"PPC-RL {held(own['max_funnel_ratio'])} the funnel on the true error (worst "
        f"{g(own['max_funnel_ratio'], 3)}, against {g(ld['max_funnel_ratio'], 3)} with "
        f"leader information) and {held(own['max_funnel_ratio_measured'])} it on the "
        f"consensus error its controller sees ({g(own['max_funnel_ratio_measured'], 3)}); "
        f"RMSE {g(own['rmse'])} m against {g(ld['rmse'])} m, energy "
        f"{g(own['control_energy'])} against {g(ld['control_energy'])} m²/s. With the "
        f"neighbours' estimates of the leader's velocity it "
        f"{held(est['max_funnel_ratio'])} the funnel on the true error (worst "
        f"{g(est['max_funnel_ratio'], 3)}) and {held(est['max_funnel_ratio_measured'])} it "
        f"on the consensus error ({g(est['max_funnel_ratio_measured'], 3)})."
    )
    return [
        Block("h2", "Fig. 1's communication graph: neighbours against leader-to-all"),
        Block(
            "p",
            "The paper's equations give every follower the leader's state; Fig. 1 draws a "
            "graph whose arrows its text does not describe, so the graph used here is "
            "ppcrl's reading of it (scenarios/paper.toml, docs/design.md departure 17). "
            "Each follower's error is then the consensus error over its in-neighbours "
            "(docs/formations.md). Nominal initial errors, same horizon.",
        ),
        Block("table", header=header, rows=rows),
        Block("p", text),
    ]


def _figures() -> list[Block]:
    out = [Block("h2", "Figures")]
    for name, cap in FIGURES:
        out.append(Block("fig", cap, path=f"figures/{name}"))
    return out


def _rules(results: dict[str, Any]) -> list[Block]:
    items = [f"**{c['claim']}** — {c['rule']}." for c in results["claims"]]
    defs = [f"`{k}`: {v}." for k, v in results["definitions"].items()]
    return [
        Block("h2", "How the verdicts are decided"),
        Block("ul", items=items),
        Block("h2", "Definitions"),
        Block("ul", items=defs),
    ]


def _departures(results: dict[str, Any]) -> list[Block]:
    p = results["plan"]
    return [
        Block("h2", "What differs from the paper"),
        Block(
            "ul",
            items=[
                "The controller is the position-level design of docs/design.md (the printed "
                "law (22) has no position feedback, see the 'literal' row); 'literal' is law "
                "(22) as printed on ξ = [ω; Δφ] with a leader feed-forward.",
                "The printed initial positions start about 25 times outside the printed funnel; "
                "the nominal run keeps their error pattern scaled to 90% of ζ(0) "
                "(scenario `paper`).",
                f"Horizon {g(p['duration_s'])} s, dt = 0.01 s, funnel μ₀ = {g(p['mu0'])} m, "
                f"μ∞ = {g(p['mu_inf'])} m, ρ = {g(p['rho'])} 1/s as printed; the paper's "
                "hardware-in-the-loop perturbations are unknown, hence the separate disturbed "
                "condition.",
                "The paper gives no definition of its convergence time or oscillation level; the "
                "ones above are this study's.",
            ],
        ),
    ]


def _symbols() -> list[Block]:
    """The symbols the tables use, before the first of them."""
    return [
        Block("h2", "Symbols"),
        Block(
            "ul",
            items=[
                "ω: a follower's position error from its slot (m, per axis x, y, z).",
                "ζ(t) = (μ₀ − μ∞)e^(−ρt) + μ∞: the prescribed bound (funnel) on |ω| (m); "
                "μ₀ its start, μ∞ its steady value, ρ its decay rate (1/s).",
                "|ω|/ζ: how much of the funnel an error uses; ≥ 1 is a violation.",
                "e: the transformed error the controller sees (unitless).",
                "χ̂_a, χ̂_c: actor and critic weights; Ψ̂: the adaptive estimate of (28); "
                "V = eᵀe + UᵀU: the cost (12).",
                "Energy: Σ ∫ UᵀU dt over the followers, U = V* − V_r the commanded velocity "
                "less the leader's (m²/s).",
                "Reversals: slope reversals of a signal beyond a small band (a measure of "
                "oscillation); convergence time: when the signal settles (definitions in "
                "the last section).",
            ],
        ),
    ]


def _pct(x: float) -> str:
    """A gap with its sign: +25.7%."""
    return ("+" if x >= 0 else "") + g(x, 3) + "%"


def _optimality(results: dict[str, Any]) -> list[Block]:
    """How close to optimal: J*, each variant's gap, IPOPT's statuses (docs/optimality.md)."""
    opt = results.get("optimality")
    if opt is None:
        return []
    variants = opt["variants"]
    paper = opt["paper"]
    rows = []
    for f in paper["followers"]:
        ip = "; ".join(
            f"{s['start']}: {s['status']}, {s['iterations']} it, dual inf. "
            f"{g(s['dual_infeasibility'], 2)}"
            for s in f["solves"]
        )
        cells = [f"{g(f['J'][v])} ({_pct(f['gap_percent'][v])})" for v in variants]
        rows.append([str(f["uav"]), g(f["J_star"]), *cells, ip])
    total = [f"{g(paper['J'][v])} (+{g(paper['formation_gap_percent'][v], 3)}%)" for v in variants]
    rows.append(["all", g(paper["J_star"]), *total, ""])
    seed_rows = []
    for cond in ("clean", "disturbed"):
        sm = opt[cond]["summary"]
        for v in variants:
            gp = sm["gap_percent"][v]
            seed_rows.append([cond, v, g(gp["median"], 3), g(gp["min"], 3), g(gp["max"], 3)])
    status = "; ".join(
        f"{cond}: {opt[cond]['summary']['solves']} solves, "
        + ", ".join(f"{k} {n}" for k, n in opt[cond]["summary"]["statuses"].items())
        + f", worst dual infeasibility {g(opt[cond]['summary']['worst_dual_infeasibility'], 2)}"
        for cond in ("clean", "disturbed")
    )
    return [
        Block("h2", "How close to optimal"),
        Block(
            "p",
            f"For each follower, the optimum J* of {opt['cost']}, over the whole horizon with "
            "the engine's model and step, the funnel as a state constraint and the envelope's "
            "command bounds: direct multiple shooting (CasADi), IPOPT, warm-started from the "
            "variants' trajectories (docs/optimality.md). A local optimum; the paper scenario "
            "is solved from two starts. Gap = (J − J*)/J*.",
        ),
        Block("h3", "The paper scenario (nominal initial errors)"),
        Block(
            "table",
            header=["UAV", "J*", *[f"{v} J (gap)" for v in variants], "IPOPT"],
            rows=rows,
        ),
        Block("h3", f"Over {opt['clean']['summary']['n']} seeds: the formation's gap (%)"),
        Block("table", header=["condition", "variant", "median", "min", "max"], rows=seed_rows),
        Block("p", f"IPOPT: {status}."),
        *_peer(opt.get("mpc")),
    ]


def _peer(peer: dict[str, Any] | None) -> list[Block]:
    """The receding-horizon MPC beside PPC-RL on the same J* (docs/optimality.md)."""
    if peer is None:
        return []
    rows = []
    for cond in ("clean", "disturbed"):
        sm = peer[cond]["summary"]
        for k in ("mpc", "ppc-rl"):
            d = sm[k]
            cpu = f"{g(d['compute_per_step_ms'], 3)} ms" if k == "mpc" else "—"
            rows.append(
                [
                    cond,
                    k,
                    g(d["gap_percent"], 3),
                    g(d["cost_integral"]),
                    g(d["rmse"], 3),
                    g(d["steady_rmse"], 3),
                    g(d["worst_max_funnel_ratio"], 3),
                    g(d["control_energy"], 3),
                    cpu,
                ]
            )
    c, dd = peer["clean"]["summary"], peer["disturbed"]["summary"]
    hosts = sorted({r["host"] for cond in ("clean", "disturbed") for r in peer[cond]["runs"]})
    return [
        Block("h3", "The peer: receding-horizon MPC (`--controller mpc`)"),
        Block(
            "p",
            "Nonlinear MPC on the engine's model, cost and constraints (docs/optimality.md): "
            "every 0.1 s a 2 s horizon, the funnel as a constraint, the nominal rates, an "
            "offset-free disturbance estimate; medians over the paper scenario and the first "
            f"{c['n'] - 1} seeds of each condition ({c['n']} runs each), gaps to the same "
            f"J*. Fallbacks: {c['mpc']['fallbacks']} of {c['mpc']['solves']} solves clean, "
            f"{dd['mpc']['fallbacks']} of {dd['mpc']['solves']} disturbed; MPC nearer J* than "
            f"PPC-RL in {c['mpc_nearer']} of {c['n']} clean and {dd['mpc_nearer']} of "
            f"{dd['n']} disturbed runs. Compute per step is the formation's solve time per "
            f"control step, measured on {', '.join(hosts)} when first run (cached).",
        ),
        Block(
            "table",
            header=[
                "condition",
                "kind",
                "gap %",
                "J",
                "RMSE m",
                "steady m",
                "worst ω/ζ",
                "energy",
                "compute/step",
            ],
            rows=rows,
        ),
    ]


def build(results: dict[str, Any]) -> list[Block]:
    """All blocks of the report."""
    meta = results["meta"]
    p = results["plan"]
    quick = "QUICK mode (short horizon, few seeds: not for conclusions); " if p["quick"] else ""
    head = [
        Block("h1", "Reproduction of the simulation study (§4): ablation, sensitivity, claims"),
        Block("p", f"Paper: {results['paper']['citation']}."),
        Block(
            "p",
            f"Generated by `{meta['command']}` (ppcrl {meta['version']}) in "
            f"{g(meta['wall_time_s'], 3)} s of wall time, {meta['runs']} simulated "
            f"runs; {quick}horizon {g(p['duration_s'])} s, {p['n_seeds']} seeds. "
            "Every number below is in `results.json` (rounded here); per-run metrics "
            "are under `per-run/`.",
        ),
    ]
    return [
        *head,
        *_symbols(),
        *_verdicts(results),
        *_findings(results),
        *_table3(results),
        *_seeds(results),
        *_optimality(results),
        *_table2(results),
        *_topology(results),
        *_figures(),
        *_rules(results),
        *_departures(results),
    ]


# ---------------------------------------------------------------- rendering


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append("#" * int(b.kind[1]) + " " + b.text)
        elif b.kind == "p":
            out.append(b.text)
        elif b.kind == "ul":
            out.append("\n".join(f"- {i}" for i in b.items or []))
        elif b.kind == "table":
            hdr = b.header or []
            lines = [
                "| " + " | ".join(_md_cell(h) for h in hdr) + " |",
                "|" + "|".join("---" for _ in hdr) + "|",
            ]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows or []]
            out.append("\n".join(lines))
        elif b.kind == "fig":
            out.append(f"![{b.text}]({b.path})\n\n*{b.text}*")
        out.append("")
    return "\n".join(out)


def _inline(text: str) -> str:
    """Escape, then **bold** and `code` as in the Markdown."""
    parts = html.escape(text).split("**")
    s = "".join(f"<b>{p}</b>" if k % 2 else p for k, p in enumerate(parts))
    parts = s.split("`")
    return "".join(f"<code>{p}</code>" if k % 2 else p for k, p in enumerate(parts))


CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.85em}
td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top}th{background:#f3f3f3}
img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}code{background:#f5f5f5}
figcaption{font-style:italic}"""


def to_html(blocks: list[Block], base: Path) -> str:
    """Standalone HTML; figures read from base/path and inlined as base64 PNG."""
    out = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(blocks[0].text)}</title><style>{CSS}</style></head><body>",
    ]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{_inline(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{_inline(b.text)}</p>")
        elif b.kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items or []) + "</ul>")
        elif b.kind == "table":
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header or [])
            body = "".join(
                "<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>"
                for row in b.rows or []
            )
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif b.kind == "fig":
            data = base64.b64encode((base / b.path).read_bytes()).decode("ascii")
            out.append(
                f"<figure><img alt='{html.escape(b.text)}' "
                f"src='data:image/png;base64,{data}'><figcaption>"
                f"{html.escape(b.text)}</figcaption></figure>"
            )
    out.append("</body></html>")
    return "\n".join(out)
