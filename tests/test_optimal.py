"""The optimal-control reference: checked against Riccati, and against the engine's own
model and cost."""

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from ppcrl import load_scenario, simulate
from ppcrl.core import layout as L
from ppcrl.engine.setup import resolve
from ppcrl.optimal.follower import cost_of, optimum, problem
from ppcrl.optimal.follower import simulate as fly
from ppcrl.optimal.gap import gaps
from ppcrl.optimal.ocp import solve
from ppcrl.reproduce.study import DISTURBED

# one axis of the model linearised about the leader: position error ω, speed error δv,
# ω̇ = δv, δv̇ = η (u − δv), u the speed command's error; cost ω² + u² (Q, R)
ETA = 1.0
A = np.array([[0.0, 1.0], [0.0, -ETA]])
B = np.array([[0.0], [ETA]])
Q, R = np.diag([1.0, 0.0]), np.array([[1.0]])
X0 = np.array([3.0, -0.5])


def _lq(dt: float, n: int):
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)

    def f(s):
        return ca.mtimes(ca.DM(A), s) + ca.mtimes(ca.DM(B), u)

    a = f(x)
    b = f(x + dt / 2 * a)
    c = f(x + dt / 2 * b)
    e = f(x + dt * c)
    step = ca.Function("step", [x, u, p], [x + dt / 6 * (a + 2 * b + 2 * c + e)])
    cost = dt * (ca.mtimes([x.T, ca.DM(Q), x]) + ca.mtimes([u.T, ca.DM(R), u]))
    stage = ca.Function("stage", [x, u, p], [cost])
    guess_x, guess_u = np.tile(X0, (n + 1, 1)), np.zeros((n, 1))
    return solve(step, stage, X0, np.zeros((n + 1, 1)), guess_x, guess_u)


def _rk4_matrices(dt: float):
    """x_{k+1} = Φ x_k + Γ u_k: classical RK4 of ẋ = A x + B u with u held, exactly."""
    Ad = A * dt
    eye = np.eye(2)
    phi = eye + Ad + Ad @ Ad / 2 + Ad @ Ad @ Ad / 6 + Ad @ Ad @ Ad @ Ad / 24
    gam = (eye * dt + Ad * dt / 2 + Ad @ Ad * dt / 6 + Ad @ Ad @ Ad * dt / 24) @ B
    return phi, gam


def test_lq_optimum_matches_riccati_discrete_exactly_and_continuous_within_one_percent():
    dt, n = 0.01, 2000
    sol = _lq(dt, n)
    assert sol.success and sol.status == "Solve_Succeeded"
    # the same discrete problem by the backward Riccati recursion
    phi, gam = _rk4_matrices(dt)
    P = np.zeros((2, 2))
    for _ in range(n):
        K = np.linalg.solve(R * dt + gam.T @ P @ gam, gam.T @ P @ phi)
        P = Q * dt + K.T @ (R * dt) @ K + (phi - gam @ K).T @ P @ (phi - gam @ K)
    assert sol.cost == pytest.approx(float(X0 @ P @ X0), rel=1e-6)
    # and the continuous infinite-horizon LQR (20 s is long for these rates)
    Pc = solve_continuous_are(A, B, Q, R)
    assert sol.cost == pytest.approx(float(X0 @ Pc @ X0), rel=0.01)


@pytest.mark.parametrize("disturbed", [False, True])
def test_the_problem_is_the_engines_model_and_cost(disturbed):
    over = {"sim.duration": 8.0, **(DISTURBED if disturbed else {})}
    sc = load_scenario("paper", overrides=over)
    res = simulate(sc)
    r = resolve(sc)
    for i in range(r.count):
        pb = problem(r, res.leader_log, i)
        states = res.log[:, L.LOG_STATE : L.LOG_STATE + 6, i]
        commands = res.log[:, L.LOG_CMD : L.LOG_CMD + 3, i]
        # the commands flown through the problem's model give the engine's states
        assert np.abs(fly(pb, commands) - states).max() < 1e-9
        # and their cost is the engine's cost_integral
        engine = res.metrics["per_uav"][i]["cost_integral"]
        assert cost_of(pb, states, commands) == pytest.approx(engine, rel=1e-10)


def test_the_optimum_is_below_every_variant_keeps_the_funnel_and_is_flyable():
    sc = load_scenario("paper", overrides={"sim.duration": 10.0})
    rows = gaps(sc, starts=("ppc-rl", "no-rl"))
    for g in rows:
        assert all(s.success and s.dual_infeasibility < 1e-6 for s in g.solves)
        assert g.spread < 1e-6 * g.optimum  # the two starts agree
        for v in ("ppc-rl", "no-rl", "no-ppc"):
            assert g.optimum < g.cost[v]
    res = simulate(sc)
    pb = problem(resolve(sc), res.leader_log, 0)
    states = res.log[:, L.LOG_STATE : L.LOG_STATE + 6, 0]
    commands = res.log[:, L.LOG_CMD : L.LOG_CMD + 3, 0]
    sol = optimum(pb, states, commands)
    # the optimal commands, flown by the model, give its states and its J
    assert np.abs(fly(pb, sol.u) - sol.x).max() < 1e-6
    assert cost_of(pb, sol.x, sol.u) == pytest.approx(sol.cost, rel=1e-6)
    par = pb.params
    w = sol.x[1:, :3] - par[1:, 0:3] - par[1:, 6:9]
    assert (np.abs(w) < par[1:, 9:12]).all()  # inside the funnel


def test_cli_prints_the_gaps_and_refuses_unknown_variants():
    from typer.testing import CliRunner

    from ppcrl.cli import app

    runner = CliRunner()
    res = runner.invoke(
        app, ["optimal", "paper", "--set", "sim.duration=4", "--controllers", "ppc-rl,no-rl"]
    )
    assert res.exit_code == 0, res.output
    assert "Solve_Succeeded" in res.output and "ppc-rl (gap)" in res.output
    bad = runner.invoke(app, ["optimal", "paper", "--controllers", "ppc-rl,bogus"])
    assert bad.exit_code == 2
    assert bad.output.strip() == "error: --controllers: each must be one of " + ", ".join(
        ("ppc-rl", "no-rl", "no-ppc", "literal", "mpc")
    )


def test_the_cache_key_of_the_optimum_ignores_the_mpc_peers_settings():
    from ppcrl.optimal.study import problem_text

    base = problem_text(load_scenario("paper"))
    assert base == problem_text(load_scenario("paper", ["controller.mpc.horizon_s=1.0"]))
    assert base != problem_text(load_scenario("paper", ["sim.seed=3"]))
    assert base != problem_text(load_scenario("paper", ["controller.k_a=1.2"]))
