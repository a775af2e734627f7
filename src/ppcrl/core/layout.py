"""Row indices of the batched parameter, state, accumulator and log arrays.

Arrays are structure-of-arrays: row = quantity, column = agent (or run), so the engine's
inner loops walk contiguous memory. Every index below is handed out by a `Rows` builder
from a field's name and width, in order, so no index is written by hand; Numba treats
the resulting module constants as compile-time constants. `ppcrl.engine.batch` fills the
rows; `ppcrl.core.record` copies them into the per-agent records the step reads.
"""

from ppcrl.core.kinds import KINDS, LITERAL, MPC, NO_PPC, NO_RL, PPC_RL

__all__ = ["KINDS", "LITERAL", "MPC", "NO_PPC", "NO_RL", "PPC_RL", "Rows"]


class Rows:
    """Consecutive rows handed out by name: `X = rows("x")`, `OFF = rows("offset", 3)`.

    `names` lists one name per row: a field of width 3 gets the suffixes _x, _y, _z, wider
    ones _0, _1, …, unless `each` names every row; `size` is the rows handed out so far.
    """

    def __init__(self) -> None:
        self.names: list[str] = []

    @property
    def size(self) -> int:
        return len(self.names)

    def __call__(self, name: str, width: int = 1, each: tuple[str, ...] = ()) -> int:
        first = self.size
        if each:
            if len(each) != width:
                raise ValueError(f"{name}: {width} rows, {len(each)} names")
            self.names.extend(each)
        elif width == 1:
            self.names.append(name)
        else:
            ends = ("_x", "_y", "_z") if width == 3 else tuple(f"_{j}" for j in range(width))
            self.names.extend(name + s for s in ends)
        return first


# ---- per-agent float parameters P (NP, N) ----
_p = Rows()
OFF = _p("offset", 3)  # desired offset from the leader p_ir (m)
MU0 = _p("mu0", 3)  # funnel μ₀ per axis (m)
MU_INF = _p("mu_inf")  # funnel μ∞ (m)
RHO = _p("rho")  # funnel rate ρ (1/s)
ETA = _p("eta", 3)  # true autopilot rates η + Δη (v, ψ, θ) (1/s)
ETA_NOM = _p("eta_nominal", 3)  # nominal rates known to the controller (1/s)
GAIN_C = _p("c")
GAIN_A = _p("a")
GAIN_B = _p("b")
K_C = _p("k_c")  # critic gain
K_A = _p("k_a")  # actor gain
K_V = _p("k_v")  # speed overdrive
V_MIN = _p("speed_min")  # envelope speed limits (m/s)
V_MAX = _p("speed_max")
PITCH_MAX = _p("pitch_max")  # envelope pitch limit (rad)
ALONG_MIN = _p("along_min")  # along-track speed ratio limits of the correction (× v_r)
ALONG_MAX = _p("along_max")
CROSS = _p("cross")  # cross-track correction limit (× v_r)
VERT = _p("vertical")  # vertical correction limit (× v_r)
CMD_V_MIN = _p("cmd_speed_min")  # actuator command saturation (m/s)
CMD_V_MAX = _p("cmd_speed_max")
CMD_PITCH_MAX = _p("cmd_pitch_max")  # (rad)
RATE_V = _p("rate_speed")  # command rate limits: m/s², rad/s, rad/s (inf = off)
RATE_PSI = _p("rate_course")
RATE_TH = _p("rate_pitch")
NOISE_SD = _p("noise_sigma")  # position noise σ (m)
BIAS = _p("bias", 3)  # position bias (m)
DRIFT_SD = _p("drift_sigma")  # drift stationary σ (m)
DRIFT_TAU = _p("drift_tau")  # drift correlation time (s)
NAV_QW = _p("nav_wind_walk")  # the filter's velocity-disturbance walk q ((m/s)²/s)
LOSS_P = _p("loss_probability")  # leader packet loss probability
LOST_AT = _p("lost_at")  # time the follower is lost (s; inf = never)
# disturbance l(t): constant (3), then amplitude, frequency (Hz), phase (rad), 9 each
DIST = DIST_C = _p("dist_constant", 3)
DIST_A = _p("dist_amplitude", 9)
DIST_F = _p("dist_frequency", 9)
DIST_PH = _p("dist_phase", 9)
#: 1.0: OFF is a slot in the leader's frame (forward, right, up), turning with its course;
#: 2.0: the same, also pitching with the leader (`formation.pitch`);
#: 0.0: OFF is fixed in north, east, up (the paper's constant offsets)
FRAME = _p("frame")
#: the command (v*, ψ*, θ*) a controller written in Python set for the coming chunk of
#: steps (kinds in `kinds.EXTERNAL`, `ppcrl.optimal.mpc`): the only rows of P that change
#: during a run (between kernel calls, by that controller)
EXT_CMD = _p("external_command", 3)
NP = _p.size

# ---- per-agent int parameters IP (NI, N) ----
_i = Rows()
RUN = _i("run")  # run (column of the run arrays) this agent belongs to
KIND = _i("kind")  # controller variant
KEY = _i("key")  # random key
MEAS_DELAY = _i("meas_delay")  # position measurement delay (steps)
LEAD_DELAY = _i("lead_delay")  # leader-state communication delay (steps)
DIST_ON = _i("dist_on")  # 1 if l(t) is not identically zero
MEAS_ON = _i("meas_on")  # 1 if any measurement fault is active
NAV_KF = _i("nav_kalman")  # 1: the controller's position is the Kalman filter's
NAV_WARM = _i("nav_warm")  # 1: the filter starts converged (`navigation.start`)
GNSS_EVERY = _i("gnss_every")  # steps between position fixes (1: every step)
EXTRAP = _i("extrapolate")  # 1: extrapolate a held leader packet by its velocity
#: 1: the packet is formed from the neighbours' states over the communication graph
#: (`ppcrl.core.neighbours`), 0: it is the leader's (the paper's)
NBR = _i("neighbours")
#: with neighbours: 1 a message carries its sender's own velocity, 0 its estimate of the
#: leader's (`communication.velocity`)
NBR_OWN = _i("neighbours_own_velocity")
EDGE_FIRST = _i("edge_first")  # the agent's in-edges: columns EDGE_FIRST … of the edge arrays
EDGE_COUNT = _i("edge_count")
NI = _i.size

# ---- per-agent navigation state NAV (NNAV, N): the sensor's and the estimator's ----
_n = Rows()
NAV_DRIFT = _n("drift", 3)  # the sensor's drift, a Gauss–Markov state (m)
NAV_FIX = _n("fix", 3)  # the last fix, held between fixes without the estimator (m)
NAV_POS = _n("position", 3)  # the filter's position p̂ (m)
NAV_WIND = _n("wind", 3)  # its velocity disturbance ŵ (wind + l(t); m/s)
NAV_BIAS = _n("drift_estimate", 3)  # its estimate of the sensor's drift d̂ (m)
NAV_U = _n("air_velocity", 3)  # the UAV's air velocity at the previous step (m/s)
#: its covariance, one for the three axes (same model and fixes on each): the entries
#: pp, pw, pd, ww, wd, dd of the symmetric 3 × 3 over (p, w, d)
NAV_COV = _n("covariance", 6, each=("c_pp", "c_pw", "c_pd", "c_ww", "c_wd", "c_dd"))
NNAV = _n.size

# ---- per-run float parameters RP (NRP, R) ----
_rp = Rows()
LEAD0 = _rp("leader0", 6)  # leader initial state (x, y, z, v, ψ, θ)
LEAD_KV = _rp("leader_kv")  # leader speed-hold rate (1/s)
LEAD_KTH = _rp("leader_kth")  # leader pitch-hold rate (1/s)
WIND = _rp("wind", 3)  # constant wind (m/s)
GUST_A = _rp("gust_amplitude", 3)  # sinusoidal gust amplitude (m/s)
GUST_F = _rp("gust_frequency")  # sinusoidal gust frequency (Hz)
TURB_SD = _rp("turbulence_sigma", 3)  # first-order filtered-noise gust σ (m/s)
TURB_TAU = _rp("turbulence_tau")  # its correlation time (s)
# per run (one scenario), copied into each agent's record (`record.COPIED_RUN`):
# the plant's limits (`plant.*`; inf = none): |v̇| (m/s²), g tan φ_max (m/s², so |ψ̇| ≤ it/v),
# |θ̇| (rad/s)
PLANT_ACC = _rp("plant_accel_max")
PLANT_LAT = _rp("plant_lateral_max")
PLANT_Q = _rp("plant_pitch_rate_max")
# the limits-aware law (`controller.limits`; inf = none): the command steps from the state
# by at most |v* − v| (m/s), |ψ* − ψ| (rad), |θ* − θ| (rad), what the actuators' rate
# limits let the nominal autopilot follow; and each axis of U_p (along, cross, vertical)
# by the speed it can brake from, √(K1 |ω| + K3²) − K3 + D (`controller.brake_speed`):
# K1 = 2a, K3 = a τ for the axis's deceleration a and lag τ (K1 = 0, K3 = −inf: no bound),
# D the disturbance's constant part on that axis (m/s)
GOV_V = _rp("governor_speed")
GOV_PSI = _rp("governor_course")
GOV_TH = _rp("governor_pitch")
BRK_K1 = _rp("brake_k1", 3)
BRK_K3 = _rp("brake_k3", 3)
BRK_D = _rp("brake_disturbance", 3)
# the separation filter (`safety.filter`; docs/safety.md): on (1.0) or off, the distance it
# keeps (m) and the barrier's rate γ (1/s)
SAFE_ON = _rp("safety_on")
SAFE_D = _rp("safety_distance")
SAFE_G = _rp("safety_gain")
NRP = _rp.size

# ---- per-run int parameters RIP (NRI, R) ----
_ri = Rows()
R_KEY = _ri("key")
R_NSEG = _ri("segments")
R_FIRST = _ri("first")  # first agent column of the run
R_COUNT = _ri("count")  # number of followers in the run
NRI = _ri.size

# ---- edges of the communication graph: float EDGE (NEDGE, E), int EDGEI (NEDGEI, E);
# each agent's in-edges are consecutive (IP rows EDGE_FIRST, EDGE_COUNT)
_e = Rows()
E_ON = _e("on")  # the edge carries information for t in [on, off) (s): switching graphs
E_OFF = _e("off")
NEDGE = _e.size
_ei = Rows()
E_SRC = _ei("source")  # the sending agent's column, or −1: the leader
E_DST = _ei("receiver")  # the receiving agent's column (not read by the kernel: for checks)
NEDGEI = _ei.size

# ---- leader segments SEG (S, 4, R): start time (s), speed (m/s), course rate (rad/s), pitch (rad)
_sg = Rows()
SEG_START = _sg("start")
SEG_SPEED = _sg("speed")
SEG_RATE = _sg("course_rate")
SEG_PITCH = _sg("pitch")

# ---- per-agent accumulators ACC (NACC, N), over samples k = 0..n ----
_a = Rows()
A_W2 = _a("w2")  # Σ over axes and samples of ω² (m²), true error
A_WABS = _a("wabs")  # Σ |ω| (m)
A_E2 = _a("e2")  # Σ e² (transformed error, true)
A_EABS = _a("eabs")
A_Q2 = _a("q2")  # Σ (ω/ζ)²
A_QABS = _a("qabs")
A_STEADY = _a("steady", 6)  # the same six sums over the steady window (t ≥ steady_from)
A_MAX_RATIO = _a("max_ratio")  # max over axes and samples of |ω|/ζ (true)
A_VIOL = _a("violations")  # samples with any |ω_k|/ζ_k ≥ 1
A_ENERGY = _a("energy")  # ∫ UᵀU dt (m²/s), U = commanded velocity minus leader velocity
A_LAST_BAD = _a("last_bad")  # last sample index with any |ω_k| > μ∞ (−1 if none)
A_N = _a("n")  # samples counted
A_N_STEADY = _a("n_steady")  # samples in the steady window
A_MAX_RATIO_MEAS = _a("max_ratio_measured")  # max ratio of the error the controller saw
A_LOST_T = _a("lost_time")  # time the agent was lost (inf if never)
A_COST = _a("cost")  # ∫ V dt, V = eᵀe + UᵀU
A_SAFE = _a("safety_active")  # samples at which the separation filter changed V_d
#: what the controller saw at its last sample, for a controller written in Python (kinds
#: in `kinds.EXTERNAL`; written by their law only): the position it measured (m) and the
#: leader packet (x, y, z, v, ψ, θ)
A_SEEN_POS = _a("seen_position", 3)
A_SEEN_LEAD = _a("seen_leader", 6)
NACC = _a.size

# ---- per-run accumulators RACC (NRACC, R) ----
_ra = Rows()
R_SEP_MIN = _ra("separation_min")  # minimum pairwise separation (m)
R_DIV_STEP = _ra("diverged_step")  # step at which the run turned non-finite (−1 if never)
NRACC = _ra.size

# ---- logged per-agent variables (LOG rows), then 2 L node means (L = RBF nodes) ----
_lg = Rows()
LOG_STATE = _lg("state", 6, ("x", "y", "z", "v", "psi", "theta"))
LOG_CMD = _lg("cmd", 3, ("v_cmd", "psi_cmd", "theta_cmd"))
LOG_OMEGA = _lg("omega", 3)  # true position error (m)
LOG_ZETA = _lg("zeta", 3)  # funnel (m)
LOG_E = _lg("e", 3)  # transformed error the controller used
LOG_PSI_HAT = _lg("psi_hat")
LOG_ACTOR_NORM = _lg("actor_norm")
LOG_CRITIC_NORM = _lg("critic_norm")
LOG_COST = _lg("cost_V")
LOG_ACTOR_OUT = _lg("actor_out_norm")
LOG_NAMES_FIXED = tuple(_lg.names)
NLOG_FIXED = _lg.size
