"""Receding-horizon nonlinear MPC, the controller kind "mpc": the peer a control engineer
would pick, on the engine's model, cost and constraints.

Every `controller.mpc.interval_s` (a whole number B of steps) each flying follower solves,
by direct multiple shooting (CasADi + IPOPT), the problem of `ppcrl.optimal.follower` over
the next `horizon_s` (H blocks of B steps), and flies the first block's command:

    min Σ_{b<H} Σ_{j<B} dt · ( Σ_a e_a(x_{b,j})² + ‖V*(u_b) − V_r(τ_{b,j})‖² )
    s.t. x_{b,j+1} = RK4(x_{b,j}, u_b),  |ω_a(x_{b+1,0})| ≤ (1 − FUNNEL_MARGIN) ζ_a,
         the envelope's and actuators' bounds on (v*, |θ*|),

the report's J integrand (`follower.functions`), with the command held over each block
(the shooting nodes are the blocks' ends). What the controller knows is what the other
kinds know: its own state (with faults, the position it measured at the previous step,
carried one step on by its own velocity: the solve's delay), the leader packet (with
faults the one it last received, carried one step on), the path's course rate, the
nominal rates η (not η + Δη); the disturbance and the wind only through an offset-free
estimate d̂ + ḋ̂ τ of a velocity disturbance, corrected each interval by the last
prediction's position miss (gains `disturbance_gain`, `disturbance_rate_gain`). The
leader is predicted at constant speed, course rate and pitch. Between the nodes the
transform e = 2 artanh(q) is continued beyond |q| = 1 − FUNNEL_MARGIN by its second-order
Taylor polynomial, so the problem is defined everywhere and IPOPT may start outside the
funnel.

A solve warm-starts from the previous plan shifted one block. When IPOPT does not end
"Solve_Succeeded" or "Solved_To_Acceptable_Level", the follower flies the next block of
its previous plan (the fallback, counted); with none, the leader's (v, ψ, θ). The engine
then applies the actuator limits and measures U, V, J, the funnel and the metrics exactly
as for every kind (`ppcrl.core.step._external_law`). Deterministic: the same inputs give
IPOPT the same iterations; only the compute times vary.
"""

import math
import time
from collections import Counter
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ppcrl.core import layout as L
from ppcrl.engine.batch import Batch, has_faults
from ppcrl.optimal.follower import FUNNEL_MARGIN, _rhs

#: the course command stays this close to the leader's predicted course (rad)
COURSE_SPAN = 0.5 * math.pi
#: IPOPT's endings that count as solved
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class Structure:
    """What one compiled NLP fixes: blocks H, RK4 substeps per block B, their step h (s),
    nominal rates η (1/s), the command bounds (v*, θ*), the funnel constraint, IPOPT's
    limits."""

    blocks: int
    substeps: int
    h: float
    eta: tuple[float, float, float]
    speed: tuple[float, float]
    pitch: float
    funnel: bool
    max_iter: int
    tol: float


def _error(w, z):
    """e = 2 artanh(w/z), continued by its Taylor polynomial of order 2 beyond
    |w/z| = 1 − FUNNEL_MARGIN (C², finite everywhere)."""
    q = w / z
    q0 = 1.0 - FUNNEL_MARGIN
    e0 = 2.0 * math.atanh(q0)
    d1 = 2.0 / (1.0 - q0 * q0)
    d2 = 4.0 * q0 / (1.0 - q0 * q0) ** 2
    up = e0 + d1 * (q - q0) + 0.5 * d2 * (q - q0) ** 2
    down = -e0 + d1 * (q + q0) - 0.5 * d2 * (q + q0) ** 2
    inner = ca.log((1.0 + ca.fmin(ca.fmax(q, -q0), q0)) / (1.0 - ca.fmin(ca.fmax(q, -q0), q0)))
    return ca.if_else(q > q0, up, ca.if_else(q < -q0, down, inner))


class Solver:
    """One NLP of `Structure`, built once, solved for any follower and time.

    Parameters of a solve: x0 (6,), the slot (3,), the estimated disturbance d̂ (3, m/s,
    added to the velocity) and, at the M = H·B + 1 substep times τ_j = j h ahead, the
    predicted leader position and velocity and ζ (3, M) each.
    """

    def __init__(self, st: Structure) -> None:
        self.st = st
        H, B, dt = st.blocks, st.substeps, st.h
        M = H * B + 1
        eta = ca.DM(st.eta)
        X = ca.SX.sym("X", 6, H + 1)
        U = ca.SX.sym("U", 3, H)
        x0 = ca.SX.sym("x0", 6)
        slot = ca.SX.sym("slot", 3)
        d_sym, dd_sym = ca.SX.sym("d", 3), ca.SX.sym("dd", 3)
        lp = ca.SX.sym("lp", 3, M)
        lv = ca.SX.sym("lv", 3, M)
        zz = ca.SX.sym("z", 3, M)
        cost = ca.SX(0)
        g = [X[:, 0] - x0]
        h = 0.5 * dt
        for b in range(H):
            x, u = X[:, b], U[:, b]
            vel = u[0] * ca.vertcat(
                ca.cos(u[2]) * ca.cos(u[1]), ca.cos(u[2]) * ca.sin(u[1]), ca.sin(u[2])
            )
            for j in range(B):
                m = b * B + j
                # the estimated disturbance d̂ + ḋ̂ τ, held over the substep at its middle
                dist = ca.vertcat(d_sym + dd_sym * ((m + 0.5) * dt), ca.SX.zeros(3))
                w = x[:3] - lp[:, m] - slot
                e = _error(w, zz[:, m]) if st.funnel else w
                cost += dt * (ca.sumsqr(e) + ca.sumsqr(vel - lv[:, m]))
                k1 = _rhs(x, u, eta) + dist
                k2 = _rhs(x + h * k1, u, eta) + dist
                k3 = _rhs(x + h * k2, u, eta) + dist
                k4 = _rhs(x + dt * k3, u, eta) + dist
                x = x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            g.append(X[:, b + 1] - x)
        n_eq = 6 * (H + 1)
        if st.funnel:
            for b in range(1, H + 1):
                m = b * B
                w = X[:3, b] - lp[:, m] - slot
                edge = (1.0 - FUNNEL_MARGIN) * zz[:, m]
                g += [w - edge, -w - edge]
        p = ca.vertcat(x0, slot, d_sym, dd_sym, ca.vec(lp), ca.vec(lv), ca.vec(zz))
        w_all = ca.vertcat(ca.vec(X), ca.vec(U))
        nlp = {"x": w_all, "f": cost, "g": ca.vertcat(*g), "p": p}
        opts = {
            "ipopt.print_level": 0,
            "ipopt.max_iter": st.max_iter,
            "ipopt.tol": st.tol,
            "ipopt.sb": "yes",
            "print_time": False,
        }
        self.nlp = ca.nlpsol("mpc", "ipopt", nlp, opts)  # type: ignore[arg-type]
        n_g = int(ca.vertcat(*g).numel())
        self.lbg = np.concatenate([np.zeros(n_eq), np.full(n_g - n_eq, -np.inf)])
        self.ubg = np.zeros(n_g)
        lo = np.array([st.speed[0], -np.inf, -st.pitch])
        hi = np.array([st.speed[1], np.inf, st.pitch])
        self.lbx = np.concatenate([np.full(6 * (H + 1), -np.inf), np.tile(lo, H)])
        self.ubx = np.concatenate([np.full(6 * (H + 1), np.inf), np.tile(hi, H)])

    def solve(self, p: np.ndarray, X: np.ndarray, U: np.ndarray, course: np.ndarray):
        """(X (H+1, 6), U (H, 3), status, iterations, wall s) from the guess X, U, with
        each block's ψ* within ±COURSE_SPAN of the leader's predicted course (H,) there
        (ψ* enters V* through cos and sin only: unbounded, a solve could wind it by 2π)."""
        H = self.st.blocks
        guess = np.concatenate([X.ravel(), U.ravel()])
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        lbx[6 * (H + 1) + 1 :: 3] = course - COURSE_SPAN
        ubx[6 * (H + 1) + 1 :: 3] = course + COURSE_SPAN
        guess = np.clip(guess, lbx, ubx)
        t0 = time.perf_counter()
        sol = self.nlp(x0=guess, p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - t0
        stats = self.nlp.stats()
        wv = np.asarray(sol["x"]).ravel()
        # CasADi's vec() is column-major: X's columns are the nodes
        Xs = wv[: 6 * (H + 1)].reshape(H + 1, 6)
        Us = wv[6 * (H + 1) :].reshape(H, 3)
        return Xs, Us, str(stats.get("return_status")), int(stats.get("iter_count", -1)), wall


_SOLVERS: dict[Structure, Solver] = {}


def solver_for(st: Structure) -> Solver:
    """The NLP of a structure, built on first use (a few tenths of a second)."""
    if st not in _SOLVERS:
        _SOLVERS[st] = Solver(st)
    return _SOLVERS[st]


def leader_ahead(packet: np.ndarray, rate: float, dt: float, m: int) -> tuple:
    """Position and velocity (3, m) of a leader at (x, y, z, v, ψ, θ) = packet flying on at
    constant speed, course rate `rate` (rad/s) and pitch, at τ = 0, dt, …, (m − 1) dt."""
    x, y, z, v, psi, th = (float(c) for c in packet)
    tau = np.arange(m) * dt
    ps = psi + rate * tau
    vh, vz = v * math.cos(th), v * math.sin(th)
    if abs(rate) > 1e-12:
        px = x + vh * (np.sin(ps) - math.sin(psi)) / rate
        py = y - vh * (np.cos(ps) - math.cos(psi)) / rate
    else:
        px = x + vh * math.cos(psi) * tau
        py = y + vh * math.sin(psi) * tau
    pos = np.stack([px, py, z + vz * tau])
    vel = np.stack([vh * np.cos(ps), vh * np.sin(ps), np.full(m, vz)])
    return pos, vel


class Mpc:
    """The NMPC of every follower of a batch of kind "mpc" (see module), as the driver's
    `ChunkController`: `before(k, batch)` sets their commands for steps k … k + every − 1.

    Parameters
    ----------
    batch : Batch
        A freshly built batch whose runs are all of kind "mpc" on the first-order plant.
    """

    def __init__(self, batch: Batch) -> None:
        first = batch.runs[0].scenario
        cfg = first.controller.mpc
        if any(r.scenario.controller.mpc != cfg for r in batch.runs):
            raise ValueError("a batch's mpc runs must share controller.mpc (structure_key)")
        dt = batch.dt
        every = round(cfg.interval_s / dt)  # whole numbers: `setup.resolve` checked them
        blocks = round(cfg.horizon_s / cfg.interval_s)
        self.every, self.blocks, self.dt = every, blocks, dt
        #: RK4 substeps per interval in the prediction (0 in the scenario: one per step)
        self.sub = cfg.substeps or every
        self.h = cfg.interval_s / self.sub
        P = batch.params.P
        n = batch.n_agents
        self.structure = []
        for i in range(n):
            lo = max(P[L.V_MIN, i], P[L.CMD_V_MIN, i])
            hi = min(P[L.V_MAX, i], P[L.CMD_V_MAX, i])
            pitch = min(P[L.PITCH_MAX, i], P[L.CMD_PITCH_MAX, i])
            eta = P[L.ETA_NOM : L.ETA_NOM + 3, i]
            self.structure.append(
                Structure(
                    blocks,
                    self.sub,
                    self.h,
                    (float(eta[0]), float(eta[1]), float(eta[2])),
                    (float(lo), float(hi)),
                    float(pitch),
                    cfg.funnel_constraint,
                    cfg.max_iter,
                    cfg.tol,
                )
            )
        self.faults = has_faults(batch)
        #: the disturbance estimate d̂ (3, n) m/s and its gain per interval
        self.gain = cfg.disturbance_gain
        self.rate_gain = cfg.disturbance_rate_gain
        self.dhat = np.zeros((3, n))
        self.ddhat = np.zeros((3, n))
        self.ahead: list[np.ndarray | None] = [None] * n
        self.plans: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n
        self.solves = np.zeros(n, dtype=np.int64)
        self.fallbacks = np.zeros(n, dtype=np.int64)
        self.iterations = np.zeros(n, dtype=np.int64)
        self.walls: list[list[float]] = [[] for _ in range(n)]
        self.statuses: list[Counter] = [Counter() for _ in range(n)]

    def before(self, k: int, batch: Batch) -> None:
        """Solve each flying follower's problem at step k; its first block's command into
        rows EXT_CMD of P."""
        P, IP, SEG, RIP = batch.params.P, batch.params.IP, batch.params.SEG, batch.params.RIP
        S, ALIVE, LS = batch.state.S, batch.state.ALIVE, batch.state.LS
        ACC, RACC = batch.acc
        dt, t = self.dt, k * self.dt
        m = self.blocks * self.sub + 1
        tau = np.arange(m) * self.h
        for i in range(batch.n_agents):
            r = int(IP[L.RUN, i])
            if ALIVE[i] != 1.0 or RACC[L.R_DIV_STEP, r] >= 0:
                continue
            x0 = S[:, i].copy()
            packet = LS[:, r].copy()
            if self.faults and k > 0:  # what it saw at k − 1, carried on by one step
                v, psi, th = x0[3], x0[4], x0[5]
                ch = math.cos(th)
                vel = v * np.array([ch * math.cos(psi), ch * math.sin(psi), math.sin(th)])
                x0[:3] = ACC[L.A_SEEN_POS : L.A_SEEN_POS + 3, i] + dt * vel
                packet = ACC[L.A_SEEN_LEAD : L.A_SEEN_LEAD + 6, i].copy()
                packet[:3] = leader_ahead(packet, 0.0, dt, 2)[0][:, 1]
            rate = float(SEG[_segment(SEG, RIP, r, t), L.SEG_RATE, r])
            lp, lv = leader_ahead(packet, rate, self.h, m)
            mu_inf, rho = P[L.MU_INF, i], P[L.RHO, i]
            z = (P[L.MU0 : L.MU0 + 3, i, None] - mu_inf) * np.exp(-rho * (t + tau)) + mu_inf
            slot = P[L.OFF : L.OFF + 3, i]
            ahead = self.ahead[i]
            T = self.every * dt
            self.dhat[:, i] += self.ddhat[:, i] * T  # the ramp carried to now
            if ahead is not None:  # offset-free: the last prediction's miss corrects both
                miss = x0[:3] - ahead
                self.dhat[:, i] += self.gain * miss / T
                self.ddhat[:, i] += self.rate_gain * miss / (T * T)
            d, dd = self.dhat[:, i], self.ddhat[:, i]
            p = np.concatenate([x0, slot, d, dd, lp.ravel("F"), lv.ravel("F"), z.ravel("F")])
            solver = solver_for(self.structure[i])
            Xg, Ug = self._guess(i, x0, packet, rate)
            course = packet[4] + rate * self.every * dt * np.arange(self.blocks)
            X, U, status, its, wall = solver.solve(p, Xg, Ug, course)
            self.solves[i] += 1
            self.iterations[i] += max(its, 0)
            self.walls[i].append(wall)
            self.statuses[i][status] += 1
            plan = self.plans[i]
            if status in SOLVED and np.isfinite(U).all():
                self.plans[i] = (X, U)
                self.ahead[i] = X[1, :3]  # where it predicts to be at the next solve
                cmd = U[0]
            else:
                self.fallbacks[i] += 1
                self.ahead[i] = None
                if plan is not None:
                    cmd = plan[1][min(1, self.blocks - 1)]
                    self.plans[i] = (
                        np.vstack([plan[0][1:], plan[0][-1:]]),
                        np.vstack([plan[1][1:], plan[1][-1:]]),
                    )
                else:
                    cmd = packet[3:6]
            P[L.EXT_CMD : L.EXT_CMD + 3, i] = cmd

    def _guess(self, i: int, x0: np.ndarray, packet: np.ndarray, rate: float):
        """The previous plan shifted one block (its first node the new state), or the
        leader's command held from x0 (Euler on the nominal model) at the first solve."""
        plan = self.plans[i]
        H = self.blocks
        if plan is not None:
            X = np.vstack([plan[0][1:], plan[0][-1:]])
            U = np.vstack([plan[1][1:], plan[1][-1:]])
            X[0] = x0
            return X, U
        U = np.tile(packet[3:6], (H, 1))
        U[:, 1] = packet[4] + rate * self.every * self.dt * np.arange(H)
        eta = np.array(self.structure[i].eta)
        X = np.empty((H + 1, 6))
        X[0] = x = x0
        for b in range(H):
            for _ in range(self.sub):  # Euler on the nominal model: a guess only
                v, psi, th = x[3], x[4], x[5]
                rate_x = np.array(
                    [
                        v * math.cos(psi) * math.cos(th),
                        v * math.sin(psi) * math.cos(th),
                        v * math.sin(th),
                        *(eta * (U[b] - x[3:6])),
                    ]
                )
                x = x + self.h * rate_x
            X[b + 1] = x
        return X, U

    def report(self, batch: Batch) -> list[dict]:
        """Per run of the batch: the solves, fallbacks, IPOPT's endings and iterations, and
        the compute (`compute`: wall times, the only entries that vary between runs)."""
        RIP = batch.params.RIP
        out = []
        for j in range(batch.n_runs):
            a, n = int(RIP[L.R_FIRST, j]), int(RIP[L.R_COUNT, j])
            cols = range(a, a + n)
            walls = np.array([w for c in cols for w in self.walls[c]])
            statuses: Counter = Counter()
            for c in cols:
                statuses.update(self.statuses[c])
            solves = int(self.solves[a : a + n].sum())
            per_step = walls.sum() / max(1, n * (batch.steps + 1)) if walls.size else 0.0
            ms = 1e3 * walls if walls.size else np.zeros(1)
            out.append(
                {
                    "horizon_s": self.blocks * self.every * self.dt,
                    "interval_s": self.every * self.dt,
                    "solves": solves,
                    "fallbacks": int(self.fallbacks[a : a + n].sum()),
                    "statuses": dict(sorted(statuses.items())),
                    "iterations_mean": float(self.iterations[a : a + n].sum() / max(1, solves)),
                    "compute": {
                        "per_step_ms": 1e3 * float(per_step),
                        "per_solve_ms_median": float(np.median(ms)),
                        "per_solve_ms_p99": float(np.percentile(ms, 99)),
                        "per_solve_ms_max": float(ms.max()),
                    },
                }
            )
        return out


def _segment(SEG: np.ndarray, RIP: np.ndarray, r: int, t: float) -> int:
    """Index of run r's path segment in force at t (`ppcrl.core.sweep.segment_at`)."""
    seg = 0
    for s in range(int(RIP[L.R_NSEG, r])):
        if SEG[s, L.SEG_START, r] <= t + 1e-9:
            seg = s
    return seg
