"""The per-agent record the step reads and writes: named rows, one value per row.

A record lives in a flat float64 buffer with a row stride `s`: row R of the record that
starts at p is `buf[p + R*s]`. The engine keeps a group's agents in tiles of T lanes
(`ppcrl.core.tile`: s = T, p = the lane), where a loop over lanes vectorizes because
every access is at a constant distance of whole rows; a driver with one agent per record
uses s = 1. The step (`ppcrl.core.step`) is written once against these rows.

Rows are handed out by `ppcrl.core.layout.Rows` from names and widths; the RBF nodes come
last, one block of NB rows per node, so that the record's length depends on the node
count alone (`rows(nodes)`).
"""

from ppcrl.core import layout as L
from ppcrl.core.layout import Rows

_r = Rows()
# ---- plant state (the first-order plant's (x, y, z, v, ψ, θ), eqs. 1–2) ----
X = _r("x")
Y = _r("y")
Z = _r("z")
V = _r("v")
PSI = _r("psi")
TH = _r("theta")
NSTATE = _r.size
# ---- the command interface every plant takes: (v*, ψ*, θ*), previous then current ----
VC = _r("v_cmd")
PC = _r("psi_cmd")
TC = _r("theta_cmd")
PH = _r("psi_hat")  # Ψ̂ of the adaptive law (28)
# ---- parameters, copied from P (`COPIED`) or derived once per gather ----
OFF = _r("offset", 3)
MU0 = _r("mu0", 3)
MU_INF = _r("mu_inf")
RHO = _r("rho")
ETA = _r("eta", 3)  # true rates of the first-order plant
KVE = _r("speed_gain")  # k_v/η_v, η_v the nominal speed rate known to the controller
GC = _r("c")
IA2 = _r("inv_2a2")  # 1/(2a²)
A2 = _r("two_a2")  # 2a² (the literal law divides by it)
GB = _r("b")
KA = _r("k_a")
KC = _r("k_c")
ETA_NOM = _r("eta_nominal", 3)  # the literal law's input gains
VMIN = _r("speed_min")
VMAX = _r("speed_max")
PMAX = _r("pitch_max")
AMIN = _r("along_min")
AMAX = _r("along_max")
CRS = _r("cross")
VRT = _r("vertical")
CVMIN = _r("cmd_speed_min")
CVMAX = _r("cmd_speed_max")
CPMAX = _r("cmd_pitch_max")
RV = _r("rate_speed")
RPSI = _r("rate_course")
RTH = _r("rate_pitch")
PACC = _r("plant_accel_max")  # the plant's limits (`layout.PLANT_ACC` …, per run)
PLAT = _r("plant_lateral_max")
PQ = _r("plant_pitch_rate_max")
GV = _r("governor_speed")  # the limits-aware law's bounds (`layout.GOV_V` …)
GPSI = _r("governor_course")
GTH = _r("governor_pitch")
BK1 = _r("brake_k1", 3)
BK3 = _r("brake_k3", 3)
BD = _r("brake_disturbance", 3)
FRAME = _r("frame")  # 1.0, 2.0: OFF is a slot in the leader's frame (`layout.FRAME`)
PPC = _r("ppc")  # 1.0 when the funnel transformation is on, else 0.0 (`kinds.PPC_ON`)
AG = _r("actor_gain")  # gain on the actor term (`kinds.ACTOR_GAIN`: 1 full, 0 none)
DECAY = _r("decay")  # e^(−b dt)
# ---- inputs of the step: the leader packet the controller uses and what it measured ----
LEAD = _r("leader", 6, ("lx", "ly", "lz", "lv", "lpsi", "ltheta"))
LVX = _r("leader_vx")  # leader velocity from the packet (m/s)
LVY = _r("leader_vy")
LVZ = _r("leader_vz")
CH = _r("leader_cos_course")
SH = _r("leader_sin_course")
LRATE = _r("leader_course_rate")  # dψ_r/dt of the leader's path (rad/s)
LPRATE = _r("leader_pitch_rate")  # dθ_r/dt of the leader, k_θ (θ_target − θ_r) (rad/s)
TRUE_LEAD = _r("true_leader", 3)  # the leader's true position (metrics; faults only)
MEAS = _r("measured", 3)  # the position the controller measured (faults only)
D0 = _r("disturbance_t0", 3)  # d at t, t + dt/2, t + dt (m/s): wind plus l(t)
DM = _r("disturbance_half", 3)
D1 = _r("disturbance_t1", 3)
KEY = _r("key")  # the agent's random key, as the bits of a float64 (`step.draws`)
ND = _r("drift_draws", 3)  # this step's standard normal draws of the drift (faults)
NZ = _r("noise_draws", 3)  # and of the position noise
# the separation filter's two most binding barriers (`tile._barriers`): V_d must satisfy
# nᵀ V_d ≥ b for each (unit normal n, m/s); b = −inf: none
SN1 = _r("barrier1_normal", 3)
SB1 = _r("barrier1_bound")
SN2 = _r("barrier2_normal", 3)
SB2 = _r("barrier2_bound")
# the command a controller written in Python computed (kinds in `kinds.EXTERNAL`)
EXT = _r("external_command", 3)
# ---- outputs of the control phase, read by the log and the integration phase ----
SLOT = _r("slot", 3)  # the slot flown now, north/east/up (OFF, turned in the leader frame)
SV = _r("slot_velocity", 3)  # leader velocity plus the slot's turning (m/s)
W = _r("omega", 3)  # true position error ω
ZE = _r("zeta", 3)  # funnel ζ
E = _r("e", 3)  # transformed error the controller used
SS = _r("s")  # s = ‖φ‖²
O = _r("actor_out", 3)  # χ̂_aᵀφ (0 with RL off)
UU = _r("uu")  # UᵀU
VCOST = _r("cost_V")  # V = eᵀe + UᵀU
DRIVE = _r("drive")  # Ψ̂ drive
FIN = _r("finite")  # finiteness probe of the new state
ACC = _r("acc", L.NACC)  # the accumulators, in layout's order
NODES = _r.size
#: rows per RBF node: φ_j, actor weights (3), critic weights (3), centre (3), gain
_n = Rows()
N_PHI = _n("phi")
N_ACTOR = _n("actor", 3)
N_CRITIC = _n("critic", 3)
N_CENTRE = _n("centre", 3)
N_GAIN = _n("gain")
NB = _n.size

#: (record row, row of P) of the parameters copied as they are
COPIED = (
    (OFF, L.OFF),
    (OFF + 1, L.OFF + 1),
    (OFF + 2, L.OFF + 2),
    (MU0, L.MU0),
    (MU0 + 1, L.MU0 + 1),
    (MU0 + 2, L.MU0 + 2),
    (ETA, L.ETA),
    (ETA + 1, L.ETA + 1),
    (ETA + 2, L.ETA + 2),
    (ETA_NOM, L.ETA_NOM),
    (ETA_NOM + 1, L.ETA_NOM + 1),
    (ETA_NOM + 2, L.ETA_NOM + 2),
    (MU_INF, L.MU_INF),
    (RHO, L.RHO),
    (GC, L.GAIN_C),
    (GB, L.GAIN_B),
    (KA, L.K_A),
    (KC, L.K_C),
    (VMIN, L.V_MIN),
    (VMAX, L.V_MAX),
    (PMAX, L.PITCH_MAX),
    (AMIN, L.ALONG_MIN),
    (AMAX, L.ALONG_MAX),
    (CRS, L.CROSS),
    (VRT, L.VERT),
    (CVMIN, L.CMD_V_MIN),
    (CVMAX, L.CMD_V_MAX),
    (CPMAX, L.CMD_PITCH_MAX),
    (RV, L.RATE_V),
    (RPSI, L.RATE_PSI),
    (RTH, L.RATE_TH),
    (FRAME, L.FRAME),
    (EXT, L.EXT_CMD),
    (EXT + 1, L.EXT_CMD + 1),
    (EXT + 2, L.EXT_CMD + 2),
)

#: (record row, row of RP) of the run's parameters copied into each of its agents' records
COPIED_RUN = (
    (PACC, L.PLANT_ACC),
    (PLAT, L.PLANT_LAT),
    (PQ, L.PLANT_Q),
    (GV, L.GOV_V),
    (GPSI, L.GOV_PSI),
    (GTH, L.GOV_TH),
    (BK1, L.BRK_K1),
    (BK1 + 1, L.BRK_K1 + 1),
    (BK1 + 2, L.BRK_K1 + 2),
    (BK3, L.BRK_K3),
    (BK3 + 1, L.BRK_K3 + 1),
    (BK3 + 2, L.BRK_K3 + 2),
    (BD, L.BRK_D),
    (BD + 1, L.BRK_D + 1),
    (BD + 2, L.BRK_D + 2),
)


def rows(nodes: int) -> int:
    """Rows of one record for an RBF of `nodes` nodes."""
    return NODES + NB * nodes
