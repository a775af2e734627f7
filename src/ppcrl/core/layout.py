"""Row indices of the batched parameter, state and accumulator arrays.

Arrays are structure-of-arrays: row = quantity, column = agent (or run), so the engine's
inner loop walks contiguous memory. Numba treats these module constants as compile-time
constants. `ppcrl.engine.batch` fills the rows; `ppcrl.core.kernel` reads them.
"""

# Controller variants (per agent, IP[KIND]).
PPC_RL, NO_RL, NO_PPC, LITERAL = 0, 1, 2, 3
KINDS = {"ppc-rl": PPC_RL, "no-rl": NO_RL, "no-ppc": NO_PPC, "literal": LITERAL}

# ---- per-agent float parameters P (NP, N) ----
OFF = 0  # desired offset from the leader p_ir, 3 rows (m)
MU0 = 3  # funnel μ₀ per axis, 3 rows (m)
MU_INF = 6  # funnel μ∞ (m)
RHO = 7  # funnel rate ρ (1/s)
ETA = 8  # true autopilot rates η + Δη (v, ψ, θ), 3 rows (1/s)
ETA_NOM = 11  # nominal rates known to the controller, 3 rows (1/s)
GAIN_C = 14  # c
GAIN_A = 15  # a
GAIN_B = 16  # b
K_C = 17  # critic gain k_c
K_A = 18  # actor gain k_a
K_V = 19  # speed overdrive k_v
V_MIN = 20  # envelope speed limits (m/s)
V_MAX = 21
PITCH_MAX = 22  # envelope pitch limit (rad)
ALONG_MIN = 23  # along-track speed ratio limits of the correction (× v_r)
ALONG_MAX = 24
CROSS = 25  # cross-track correction limit (× v_r)
VERT = 26  # vertical correction limit (× v_r)
CMD_V_MIN = 27  # actuator command saturation (m/s)
CMD_V_MAX = 28
CMD_PITCH_MAX = 29  # (rad)
RATE_V = 30  # command rate limits: m/s², rad/s, rad/s (inf = off)
RATE_PSI = 31
RATE_TH = 32
NOISE_SD = 33  # position noise σ (m)
BIAS = 34  # position bias, 3 rows (m)
DRIFT_SD = 37  # drift stationary σ (m)
DRIFT_TAU = 38  # drift correlation time (s)
LOSS_P = 39  # leader packet loss probability
LOST_AT = 40  # time the follower is lost (s; inf = never)
DIST = 41  # disturbance l(t): constant (3), then amplitude, frequency (Hz), phase (rad), 9 each
DIST_C = DIST
DIST_A = DIST + 3
DIST_F = DIST + 12
DIST_PH = DIST + 21
NP = DIST + 30

# ---- per-agent int parameters IP (NI, N) ----
RUN = 0  # run (column of the run arrays) this agent belongs to
KIND = 1  # controller variant
KEY = 2  # random key
MEAS_DELAY = 3  # position measurement delay (steps)
LEAD_DELAY = 4  # leader-state communication delay (steps)
DIST_ON = 5  # 1 if l(t) is not identically zero
MEAS_ON = 6  # 1 if any measurement fault is active
EXTRAP = 7  # 1: extrapolate a held leader packet by its velocity
NI = 8

# ---- per-run float parameters RP (NRP, R) ----
LEAD0 = 0  # leader initial state (x, y, z, v, ψ, θ), 6 rows
LEAD_KV = 6  # leader speed-hold rate (1/s)
LEAD_KTH = 7  # leader pitch-hold rate (1/s)
WIND = 8  # constant wind, 3 rows (m/s)
GUST_A = 11  # sinusoidal gust amplitude, 3 rows (m/s)
GUST_F = 14  # sinusoidal gust frequency (Hz)
TURB_SD = 15  # filtered-noise (Dryden-style, first order) gust σ, 3 rows (m/s)
TURB_TAU = 18  # its correlation time (s)
NRP = 19

# ---- per-run int parameters RIP (NRI, R) ----
R_KEY = 0
R_NSEG = 1
R_FIRST = 2  # first agent column of the run
R_COUNT = 3  # number of followers in the run
NRI = 4

# ---- leader segments SEG (S, 4, R): start time (s), speed (m/s), course rate (rad/s), pitch (rad)
SEG_START, SEG_SPEED, SEG_RATE, SEG_PITCH = 0, 1, 2, 3

# ---- per-agent accumulators ACC (NACC, N), over samples k = 0..n ----
A_W2 = 0  # Σ over axes and samples of ω² (m²), true error
A_WABS = 1  # Σ |ω| (m)
A_E2 = 2  # Σ e² (transformed error, true)
A_EABS = 3
A_Q2 = 4  # Σ (ω/ζ)²
A_QABS = 5
A_STEADY = 6  # the same six sums over the steady window (t ≥ steady_from), rows 6..11
A_MAX_RATIO = 12  # max over axes and samples of |ω|/ζ (true)
A_VIOL = 13  # samples with any |ω_k|/ζ_k ≥ 1
A_ENERGY = 14  # ∫ UᵀU dt (m²/s), U = commanded velocity minus leader velocity
A_LAST_BAD = 15  # last sample index with any |ω_k| > μ∞ (−1 if none)
A_N = 16  # samples counted
A_N_STEADY = 17  # samples in the steady window
A_MAX_RATIO_MEAS = 18  # max ratio of the error the controller saw
A_LOST_T = 19  # time the agent was lost (inf if never)
A_COST = 20  # ∫ V dt, V = eᵀe + UᵀU
NACC = 21

# ---- per-run accumulators RACC (NRACC, R) ----
R_SEP_MIN = 0  # minimum pairwise separation (m)
R_DIV_STEP = 1  # step at which the run turned non-finite (−1 if never)
NRACC = 2

# ---- logged per-agent variables (LOG rows), L = number of RBF nodes ----
LOG_NAMES_FIXED = (
    "x", "y", "z", "v", "psi", "theta", "v_cmd", "psi_cmd", "theta_cmd",
    "omega_x", "omega_y", "omega_z", "zeta_x", "zeta_y", "zeta_z",
    "e_x", "e_y", "e_z", "psi_hat", "actor_norm", "critic_norm", "cost_V", "actor_out_norm",
)  # fmt: skip
NLOG_FIXED = len(LOG_NAMES_FIXED)
