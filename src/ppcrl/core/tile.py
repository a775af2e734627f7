"""The vectorized closed loop for fault-free batches: agents in tiles of `T` lanes.

`tiles_for(nodes, lanes)` gives the tile kernel for an RBF of that many nodes, with tiles
of T = 64 lanes or, for batches smaller than that (a lone run included), SMALL_T = 8 (one
AVX-512 vector). It advances the same closed loop as `ppcrl.core.kernel` and gives the
same bits, for the groups it accepts: no sensor, link, disturbance or gust faults and no
literal law in the batch (the driver checks that), at least `MIN_AGENTS` agents in the
64-lane variant, no run already diverged, no follower lost before the end of the chunk.
It returns, per group, the step from which the general kernel must continue: k1 when the
tile kernel did the whole chunk, k0 when it refused the group, k + 1 when a run turned
non-finite at step k (the state is then exactly the general kernel's after step k, so the
hand-over changes nothing).

Why it is fast. A group's agents are copied into one flat buffer laid out as
[tile][row][lane] with a compile-time lane count `T`: quantity `R` of lane l of the tile
at base b is `buf[b + R*T + l]`. Every loop over lanes then touches one array at constant
distances of whole rows, so LLVM proves the lanes independent and vectorizes the loop
(AVX2/AVX-512), and every function it calls is scalar, branch-free and force-inlined —
including the elementary functions, which come from `ppcrl.core.libm` on every path. The
node count is a compile-time constant too (`NN`), so the loops over RBF nodes unroll
inside the lane loops; node j's φ_j, weights, centre and gain form one block of rows. The
group's leaders get the same treatment with one lane per run.

Per step: (1) per tile, the exact separation of small runs (a running minimum per lane),
then per run, leader history and log, the separation of other runs, segment targets, and
one lane loop for the leaders' velocities, copied to their agents' lanes; (2) per tile,
two lane loops — `_control` (funnel, transform, basis, actor output, command, limits,
metrics) and `_integrate` (energy, cost, Ψ̂, RK4, learning) — with logging between them;
(3) the divergence check (one vector test per tile) and one lane loop for the leaders'
RK4 steps. Each loop applies the core's scalar functions in the core's order, which is
why the bits match the general kernel's.

Compilation. The lane loops are compiled on their own and called by address
(`ppcrl.core.address`), so their code is not linked into, re-optimized and re-generated
inside the kernel; on a cold cache a helper process (`ppcrl.core.precompile`) works
through them (`ORDER`, largest first) while this process compiles the kernel and then
takes the list from the other end, loading from the cache what the helper finished.
"""

import gc
import math
import os
import subprocess
import sys
import threading
import time
import types
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit, typeof
from numba.core import types as nbt

from ppcrl.core import layout as L
from ppcrl.core.actor_critic import _learn_delta, adaptive_step, learn_factors
from ppcrl.core.address import address_of, by_address
from ppcrl.core.controller import (
    correction,
    leader_velocity,
    limits_scalar,
    velocity_command,
    velocity_error_sq,
)
from ppcrl.core.funnel import transform
from ppcrl.core.jit import NoRefcountCompiler
from ppcrl.core.libm import exp, sincos
from ppcrl.core.plant import follower_rk4, leader_rk4
from ppcrl.core.rbf import node3, node_gain
from ppcrl.core.sample import error_terms

#: lanes per tile (a compile-time constant: it is what makes row distances known)
T = 64

#: lanes per tile of the variant for small batches (fewer than T agents): one AVX-512
#: vector, so that a lone run is not mostly padding
SMALL_T = 8

#: groups with fewer agents are left to the general kernel by the T-lane variant (the
#: SMALL_T variant takes any group)
MIN_AGENTS = 16

#: runs of at most this many agents (within one tile) get the vectorized exact separation
SEP_LANES = 8

#: RBF node count the functions below are compiled for; `tiles_for` sets it per variant
#: (a compile-time constant, so that the loops over nodes unroll inside the lane loops)
NN = 7

#: the lane loops and copies: compiled apart, allocate nothing, no reference counting, no
#: Python wrapper (only the kernel calls them)
_lanes = njit(cache=True, nogil=True, error_model="numpy", _nrt=False,  # type: ignore[call-overload]
              no_cpython_wrapper=True, no_cfunc_wrapper=True, pipeline_class=NoRefcountCompiler)
#: the kernel: allocates nothing either (its work arrays come from `_Variant.scratch`), so
#: no reference counting (less code to compile) and its result goes into scratch[0]
_kernel = njit(cache=True, nogil=True, error_model="numpy", _nrt=False,  # type: ignore[call-overload]
               pipeline_class=NoRefcountCompiler)

# ---- rows of a tile (per lane) ----
X, Y, Z, V, PSI, TH = range(6)  # follower state
VC, PC, TC = 6, 7, 8  # previous / current command (v*, ψ*, θ*)
PH = 9  # Ψ̂
OFF = 10  # 3 rows
MU0 = 13  # 3 rows
MU_INF, RHO = 16, 17
ETA = 18  # 3 rows, true rates
KVE = 21  # speed gain k_v/η_v (η_v the nominal speed rate known to the controller)
GC, IA2, GB, KA, KC = 22, 23, 24, 25, 26  # c, 1/(2a²), b, k_a, k_c
VMIN, VMAX, PMAX, AMIN, AMAX, CRS, VRT = 28, 29, 30, 31, 32, 33, 34
CVMIN, CVMAX, CPMAX, RV, RPSI, RTH = 35, 36, 37, 38, 39, 40
PPC, RL, DECAY = 41, 42, 43  # kind ≠ NO_PPC, kind ≠ NO_RL (1.0/0.0), e^(−b dt)
LEAD = 44  # leader packet (x, y, z, v, ψ, θ), 6 rows (ψ, θ unused: the course is in CH, SH)
LVX, LVY, LVZ, CH, SH = 50, 51, 52, 53, 54  # leader velocity, cos/sin of its course
WIND = 55  # 3 rows, wind of the run (m/s)
W = 58  # 3 rows, position error ω (logged)
ZE = 61  # 3 rows, funnel ζ (logged)
E = 64  # 3 rows, transformed error the controller uses (logged)
SS = 67  # s = ‖φ‖²
O = 68  # 3 rows, actor output χ̂_aᵀφ (0 for NO_RL)
UU, VCOST, DRIVE, FIN = 71, 72, 73, 74  # UᵀU, V, Ψ̂ drive, finiteness probe
ACC = 75  # NACC rows, the accumulators (same order as layout's ACC)
NODES = ACC + L.NACC  # then one block of NB rows per RBF node:
NB = 11  # φ_j, actor weights (3), critic weights (3), centre (3), gain (copied per lane)


#: (tile row, row of P) of the parameters copied as they are
_COPIED = ((OFF, L.OFF), (OFF + 1, L.OFF + 1), (OFF + 2, L.OFF + 2), (MU0, L.MU0),
           (MU0 + 1, L.MU0 + 1), (MU0 + 2, L.MU0 + 2), (ETA, L.ETA), (ETA + 1, L.ETA + 1),
           (ETA + 2, L.ETA + 2), (MU_INF, L.MU_INF), (RHO, L.RHO), (GC, L.GAIN_C),
           (GB, L.GAIN_B), (KA, L.K_A), (KC, L.K_C), (VMIN, L.V_MIN), (VMAX, L.V_MAX),
           (PMAX, L.PITCH_MAX), (AMIN, L.ALONG_MIN), (AMAX, L.ALONG_MAX), (CRS, L.CROSS),
           (VRT, L.VERT), (CVMIN, L.CMD_V_MIN), (CVMAX, L.CMD_V_MAX),
           (CPMAX, L.CMD_PITCH_MAX), (RV, L.RATE_V), (RPSI, L.RATE_PSI), (RTH, L.RATE_TH))

# ---- rows of a run tile (one lane per run)
R_LS = 0  # leader state, 6 rows
R_VT, R_RATE, R_THT, R_KV, R_KTH = 6, 7, 8, 9, 10  # segment targets, hold rates
R_LV = 11  # leader velocity (3 rows), cos and sin of its course: same order as LVX … SH
NRR = 16


_A = nbt.Array(nbt.float64, 1, "C")
_IA = nbt.Array(nbt.int64, 1, "C")
_I, _F, _B, _N = nbt.int64, nbt.float64, nbt.boolean, nbt.none
# the batch arrays are never contiguous (`ppcrl.engine.padding`): layout "A"
_P2, _I2, _P3 = (nbt.Array(nbt.float64, 2, "A"), nbt.Array(nbt.int64, 2, "A"),
                 nbt.Array(nbt.float64, 3, "A"))
_C2 = nbt.Array(nbt.float64, 2, "C")
#: the lane loops the kernel calls by address (`ppcrl.core.address`), with the argument
#: and return types it calls them with: each is compiled once, on its own, not again
#: inside the kernel
_BY_ADDRESS = (("_control", (_A, _I, _F, _I, _B, _B, _F), _N), ("_integrate", (_A, _I, _F), _N),
               ("_leader_velocity", (_A, _I), _N), ("_leader_step", (_A, _I, _F), _N),
               ("_separation", (_A, _I, _IA, _A, _I, _I), _N), ("_finite", (_A, _I), _B),
               ("_gather", (_A, _I, _I, _I, _P2, _I2, _P2, _P2, _P3, _P3, _A, _P2, _P2, _P2, _C2,
                            _A, _F), _N),
               ("_scatter", (_A, _I, _I, _I, _I2, _P2, _P3, _P3, _A, _P2, _P2, _P2, _P3, _I, _F),
                _N),
               ("_log", (_A, _I, _I, _I, _P3, _I, _I), _N))
_TYPES = {name: (argtypes, restype) for name, argtypes, restype in _BY_ADDRESS}
#: the intrinsics advance_tiles calls them with: name_at(F, *args), F the addresses
(_control_at, _integrate_at, _leader_velocity_at, _leader_step_at, _separation_at,
 _finite_at, _gather_at, _scatter_at, _log_at) = (by_address(name, index, argtypes, restype)
                                for index, (name, argtypes, restype) in enumerate(_BY_ADDRESS))


def rows(nodes: int) -> int:
    """Rows of one tile for an RBF of `nodes` nodes."""
    return NODES + NB * nodes


def advance_tiles(k0, k1, n, dt, steady_from, log_every, sep_every, sep_exact,  # type: ignore[no-untyped-def]
                  params, state, acc, logs, groups, F, scratch):
    """Advance steps k0 … k1−1 of each group; the resume step per group (see module) goes
    into scratch[0].

    F: the addresses of the compiled lane loops (`_BY_ADDRESS` order; `tiles_for` passes
    them): the kernel calls them through these instead of linking their code in.
    scratch: the work arrays, sized for the largest group by `_Variant.scratch` (allocated
    in Python: no NumPy allocation is compiled in here). The first is the returned one.
    """
    resume, whole, rbuf_all, pos_all, ahead_all, sep_all, sepm_all, seg_all = scratch
    P, IP, RP, RIP, SEG, centres, widths = params
    S, CA, CC, PH_, CMD, _drift, PKT, ALIVE, _mh, LS, GUST, LH, RW = state
    ACC_, RACC = acc
    LOG, LLOG = logs
    Dl = LH.shape[0]
    nodes = centres.shape[0]
    nrow = NODES + NB * NN
    ngroups = groups.shape[0] - 1
    if nodes != NN or centres.shape[1] != 3:
        resume[:] = k0
        return
    t_last = (k1 - 1) * dt
    for g in range(ngroups):
        g0 = groups[g]
        g1 = groups[g + 1]
        a_lo = RIP[L.R_FIRST, g0]
        a_hi = RIP[L.R_FIRST, g1 - 1] + RIP[L.R_COUNT, g1 - 1]
        resume[g] = k1
        ok = True
        for r in range(g0, g1):
            if RACC[L.R_DIV_STEP, r] >= 0:
                ok = False
        for i in range(a_lo, a_hi):
            if ALIVE[i] != 1.0 or t_last >= P[L.LOST_AT, i] or IP[L.KIND, i] == L.LITERAL:
                ok = False
        if a_hi - a_lo < MIN_AGENTS:
            ok = False
        if not ok:
            resume[g] = k0
            continue
        m = a_hi - a_lo
        ntile = (m + T - 1) // T
        # one tile buffer for every group (its pages touched once): gathered rows are
        # overwritten per group, the other rows are written before they are read
        buf = whole[:ntile * nrow * T]
        _gather_at(F, buf, nrow, a_lo, a_hi, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST,
                   centres, widths, dt)
        # the group's leaders, one lane per run, and each agent's lane position
        nr = g1 - g0
        nrt = (nr + T - 1) // T
        rbuf = rbuf_all[:nrt * NRR * T]
        rbuf[:] = 0.0
        for r in range(g0, g1):
            q = _lane(r - g0, NRR)
            for c in range(6):
                rbuf[q + (R_LS + c) * T] = LS[c, r]
            rbuf[q + R_KV * T] = RP[L.LEAD_KV, r]
            rbuf[q + R_KTH * T] = RP[L.LEAD_KTH, r]
            for h in range(3):  # the general kernel's wind scratch (constant here)
                for c in range(3):
                    RW[3 * h + c, r] = RP[L.WIND + c, r] + GUST[c, r]
            seg = 0  # the last segment started by t = k0 dt (starts are sorted, see below)
            for sidx in range(RIP[L.R_NSEG, r]):
                if SEG[sidx, L.SEG_START, r] <= k0 * dt + 1e-9:
                    seg = sidx
            seg_all[r - g0] = seg
            rbuf[q + R_VT * T] = SEG[seg, L.SEG_SPEED, r]
            rbuf[q + R_RATE * T] = SEG[seg, L.SEG_RATE, r]
            rbuf[q + R_THT * T] = SEG[seg, L.SEG_PITCH, r]
        pos = pos_all[:m]
        for li in range(m):
            pos[li] = _lane(li, nrow)
        # exact separation, vectorized for runs of at most SEP_LANES agents inside one
        # tile: each lane keeps the least squared distance to the next `ahead[lane]` lanes
        # (the rest of its run) over the chunk's steps, and each run's R_SEP_MIN takes the
        # square root of its lanes' minimum when the chunk ends. That is the general
        # kernel's min over steps of √(min over pairs) exactly: √ is monotonic and
        # correctly rounded, and a minimum does not depend on order. Other runs pair up
        # agent by agent every step.
        ahead = ahead_all[:ntile * T]
        ahead[:] = 0
        lanes_sep = sep_all[:g1 - g0]
        lanes_sep[:] = False
        reach = 0
        for r in range(g0, g1):
            first = RIP[L.R_FIRST, r] - a_lo
            cnt = RIP[L.R_COUNT, r]
            if cnt <= SEP_LANES and first // T == (first + cnt - 1) // T:
                lanes_sep[r - g0] = True
                reach = max(reach, cnt - 1)
                for a in range(cnt):
                    ahead[first + a] = cnt - 1 - a
        sepm = sepm_all[:ntile * T]
        sepm[:] = math.inf
        k_done = k1 - 1
        for k in range(k0, k1):
            t = k * dt
            logging = log_every > 0 and k % log_every == 0
            sep_due = sep_exact and k % sep_every == 0
            if sep_due and reach > 0:
                for tl in range(ntile):
                    _separation_at(F, buf, tl * nrow * T, ahead, sepm, tl * T, reach)
            # ---- (1) per run: leader history and log, exact separation, leader targets.
            # The history is read only at the chunk's last step (the packet `_scatter`
            # leaves; fault-free batches have no link delay), so only that step, or the
            # step a run diverged at (below), is written.
            for r in range(g0, g1):
                q = _lane(r - g0, NRR)
                if k == k1 - 1:
                    for c in range(6):
                        LH[k % Dl, c, r] = rbuf[q + (R_LS + c) * T]
                if logging:
                    for c in range(6):
                        LLOG[k // log_every, c, r] = rbuf[q + (R_LS + c) * T]
                first = RIP[L.R_FIRST, r] - a_lo
                last = first + RIP[L.R_COUNT, r]
                if sep_due and not lanes_sep[r - g0]:
                    # min of squared distances, one square root (as above)
                    best2 = math.inf
                    for a in range(first, last):
                        pa = pos[a]
                        for b in range(a + 1, last):
                            pb = pos[b]
                            dx = buf[pa + X * T] - buf[pb + X * T]
                            dy = buf[pa + Y * T] - buf[pb + Y * T]
                            dz = buf[pa + Z * T] - buf[pb + Z * T]
                            best2 = min(best2, dx * dx + dy * dy + dz * dz)
                    RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
                # segment targets: the last segment whose start is ≤ t + 1e-9, as the
                # general kernel picks it; starts are sorted (the scenario schema checks
                # it), so that index only moves forward
                seg = seg_all[r - g0]
                moved = False
                while (seg + 1 < RIP[L.R_NSEG, r]
                       and SEG[seg + 1, L.SEG_START, r] <= t + 1e-9):
                    seg += 1
                    moved = True
                if moved:
                    seg_all[r - g0] = seg
                    rbuf[q + R_VT * T] = SEG[seg, L.SEG_SPEED, r]
                    rbuf[q + R_RATE * T] = SEG[seg, L.SEG_RATE, r]
                    rbuf[q + R_THT * T] = SEG[seg, L.SEG_PITCH, r]
            for rt in range(nrt):
                _leader_velocity_at(F, rbuf, rt * NRR * T)
            # the leader packet of each agent (what the control law reads of it: position,
            # speed, velocity, course cos/sin): its run's lane, copied to its agents' lanes
            for r in range(g0, g1):
                q = _lane(r - g0, NRR)
                first = RIP[L.R_FIRST, r] - a_lo
                lx, ly, lz, lv = (rbuf[q + R_LS * T], rbuf[q + (R_LS + 1) * T],
                                  rbuf[q + (R_LS + 2) * T], rbuf[q + (R_LS + 3) * T])
                vx, vy, vz, ch, sh = (rbuf[q + R_LV * T], rbuf[q + (R_LV + 1) * T],
                                      rbuf[q + (R_LV + 2) * T], rbuf[q + (R_LV + 3) * T],
                                      rbuf[q + (R_LV + 4) * T])
                for a in range(first, first + RIP[L.R_COUNT, r]):
                    pa = pos[a]
                    buf[pa + LEAD * T] = lx
                    buf[pa + (LEAD + 1) * T] = ly
                    buf[pa + (LEAD + 2) * T] = lz
                    buf[pa + (LEAD + 3) * T] = lv
                    buf[pa + LVX * T] = vx
                    buf[pa + LVY * T] = vy
                    buf[pa + LVZ * T] = vz
                    buf[pa + CH * T] = ch
                    buf[pa + SH * T] = sh
            for li in range(m, ntile * T):  # padding: a copy of its tile's first agent
                pa = _lane(li, nrow)
                p0 = _lane((li // T) * T, nrow)
                for c in range(4):
                    buf[pa + (LEAD + c) * T] = buf[p0 + (LEAD + c) * T]
                for c in range(5):
                    buf[pa + (LVX + c) * T] = buf[p0 + (LVX + c) * T]
            # ---- (2) per tile of agents
            for tl in range(ntile):
                b0 = tl * nrow * T
                _control_at(F, buf, b0, t, k, k > 0, k >= steady_from, dt)
                if logging:
                    _log_at(F, buf, b0, min(T, m - tl * T), nodes, LOG, k // log_every,
                            a_lo + tl * T)
                if k < n:
                    _integrate_at(F, buf, b0, dt)
            if k >= n:
                continue
            # ---- (3) per run: divergence, leader step
            diverged = False
            for tl in range(ntile):
                if _finite_at(F, buf, tl * nrow * T):
                    continue
                for li in range(tl * T, min(m, tl * T + T)):
                    if not math.isfinite(buf[pos[li] + FIN * T]):
                        r = IP[L.RUN, a_lo + li]
                        ALIVE[a_lo + li] = -1.0
                        RACC[L.R_DIV_STEP, r] = k + 1
                        diverged = True
            if diverged and k != k1 - 1:  # the history of the step handed over
                for r in range(g0, g1):
                    q = _lane(r - g0, NRR)
                    for c in range(6):
                        LH[k % Dl, c, r] = rbuf[q + (R_LS + c) * T]
            for rt in range(nrt):
                _leader_step_at(F, rbuf, rt * NRR * T, dt)
            if diverged:
                resume[g] = k + 1
                k_done = k
                break
        for r in range(g0, g1):
            q = _lane(r - g0, NRR)
            for c in range(6):
                LS[c, r] = rbuf[q + (R_LS + c) * T]
            if lanes_sep[r - g0]:
                first = RIP[L.R_FIRST, r] - a_lo
                best2 = math.inf
                for a in range(first, first + RIP[L.R_COUNT, r]):
                    best2 = min(best2, sepm[a])
                RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
        _scatter_at(F, buf, nrow, a_lo, a_hi, IP, S, CA, CC, PH_, CMD, ACC_, PKT, LH, k_done, dt)
    return


def _separation(buf, b, ahead, sepm, o, reach):  # type: ignore[no-untyped-def]
    """Lane loops: sepm[o + l] becomes the least of itself and the squared distances from
    lane l to lanes l + 1 … l + ahead[o + l]; `reach` ≥ every ahead[·] of the tile."""
    tb = buf[b:b + 4 * T]
    sm = sepm[o:o + T]
    ah = ahead[o:o + T]
    for d in range(1, reach + 1):
        for l in range(T):
            # lanes past the tile's end read the next row's start: masked below
            dx = tb[X * T + l] - tb[X * T + l + d]
            dy = tb[Y * T + l] - tb[Y * T + l + d]
            dz = tb[Z * T + l] - tb[Z * T + l + d]
            d2 = dx * dx + dy * dy + dz * dz
            cand = d2 if d <= ah[l] else math.inf
            best = sm[l]
            sm[l] = cand if cand < best else best


def _finite(buf, b):  # type: ignore[no-untyped-def]
    """Whether every lane's finiteness probe (row FIN) of the tile at b is finite."""
    bad = False
    for l in range(T):
        bad |= not math.isfinite(buf[b + FIN * T + l])
    return not bad


def _leader_velocity(rbuf, b):  # type: ignore[no-untyped-def]
    """One lane loop over runs: leader velocity and the cos/sin of its course."""
    tb = rbuf[b:b + NRR * T]
    for l in range(T):
        lvx, lvy, lvz = leader_velocity(tb[(R_LS + 3) * T + l], tb[(R_LS + 4) * T + l],
                                        tb[(R_LS + 5) * T + l])
        sh, ch = sincos(tb[(R_LS + 4) * T + l])
        tb[R_LV * T + l] = lvx
        tb[(R_LV + 1) * T + l] = lvy
        tb[(R_LV + 2) * T + l] = lvz
        tb[(R_LV + 3) * T + l] = ch
        tb[(R_LV + 4) * T + l] = sh


def _leader_step(rbuf, b, dt):  # type: ignore[no-untyped-def]
    """One lane loop over runs: the leader's RK4 step (3) with its segment targets."""
    tb = rbuf[b:b + NRR * T]
    for l in range(T):
        nx, ny, nz, nv, npsi, nth = leader_rk4(
            tb[R_LS * T + l], tb[(R_LS + 1) * T + l], tb[(R_LS + 2) * T + l],
            tb[(R_LS + 3) * T + l], tb[(R_LS + 4) * T + l], tb[(R_LS + 5) * T + l],
            tb[R_VT * T + l], tb[R_RATE * T + l], tb[R_THT * T + l], tb[R_KV * T + l],
            tb[R_KTH * T + l], dt)
        tb[R_LS * T + l] = nx
        tb[(R_LS + 1) * T + l] = ny
        tb[(R_LS + 2) * T + l] = nz
        tb[(R_LS + 3) * T + l] = nv
        tb[(R_LS + 4) * T + l] = npsi
        tb[(R_LS + 5) * T + l] = nth


def _lane(li, nrow):  # type: ignore[no-untyped-def]
    """Index of row 0 of the group's agent li in the tile buffer."""
    return (li // T) * nrow * T + li % T


def _gather(buf, nrow, a_lo, a_hi, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres,
            widths, dt):  # type: ignore[no-untyped-def]
    """Copy the group's agents into the tile buffer (state, parameters, accumulators), row
    by row so that each source row is read in order.

    The lanes of the last tile beyond the group's agents hold copies of that tile's first
    agent: they are computed with the rest and never read back.
    """
    nodes = CA.shape[0]
    m = a_hi - a_lo
    nl = (m + T - 1) // T * T
    for c in range(6):
        for li in range(nl):
            i = a_lo + li if li < m else a_lo + (li // T) * T
            buf[_lane(li, nrow) + c * T] = S[c, i]
    for c in range(3):
        for li in range(nl):
            i = a_lo + li if li < m else a_lo + (li // T) * T
            buf[_lane(li, nrow) + (VC + c) * T] = CMD[c, i]
    for c in range(len(_COPIED)):
        row, src = _COPIED[c]
        for li in range(nl):
            i = a_lo + li if li < m else a_lo + (li // T) * T
            buf[_lane(li, nrow) + row * T] = P[src, i]
    for c in range(L.NACC):
        for li in range(nl):
            i = a_lo + li if li < m else a_lo + (li // T) * T
            buf[_lane(li, nrow) + (ACC + c) * T] = ACC_[c, i]
    for j in range(nodes):
        gain = node_gain(widths[j])
        for c in range(3):
            for li in range(nl):
                i = a_lo + li if li < m else a_lo + (li // T) * T
                q = _lane(li, nrow) + (NODES + NB * j) * T
                buf[q + (1 + c) * T] = CA[j, c, i]
                buf[q + (4 + c) * T] = CC[j, c, i]
                buf[q + (7 + c) * T] = centres[j, c]
                buf[q + 10 * T] = gain
    for li in range(nl):
        i = a_lo + li if li < m else a_lo + (li // T) * T
        p = _lane(li, nrow)
        buf[p + PH * T] = PH_[i]
        buf[p + KVE * T] = P[L.K_V, i] / P[L.ETA_NOM, i]
        buf[p + IA2 * T] = 1.0 / (2.0 * P[L.GAIN_A, i] * P[L.GAIN_A, i])
        buf[p + DECAY * T] = exp(-P[L.GAIN_B, i] * dt)
        kind = IP[L.KIND, i]
        buf[p + PPC * T] = 0.0 if kind == L.NO_PPC else 1.0
        buf[p + RL * T] = 0.0 if kind == L.NO_RL else 1.0
        r = IP[L.RUN, i]
        for c in range(3):
            buf[p + (WIND + c) * T] = RP[L.WIND + c, r] + GUST[c, r]


def _scatter(buf, nrow, a_lo, a_hi, IP, S, CA, CC, PH_, CMD, ACC_, PKT, LH, k_done, dt):  # type: ignore[no-untyped-def]
    """Copy the tile buffer back into the batch arrays (and the leader packet of k_done),
    row by row."""
    nodes = CA.shape[0]
    Dl = LH.shape[0]
    for c in range(6):
        for i in range(a_lo, a_hi):
            S[c, i] = buf[_lane(i - a_lo, nrow) + c * T]
    for c in range(3):
        for i in range(a_lo, a_hi):
            CMD[c, i] = buf[_lane(i - a_lo, nrow) + (VC + c) * T]
    for i in range(a_lo, a_hi):
        PH_[i] = buf[_lane(i - a_lo, nrow) + PH * T]
    for c in range(L.NACC):
        for i in range(a_lo, a_hi):
            ACC_[c, i] = buf[_lane(i - a_lo, nrow) + (ACC + c) * T]
    for j in range(nodes):
        for c in range(3):
            for i in range(a_lo, a_hi):
                q = _lane(i - a_lo, nrow) + (NODES + NB * j) * T
                CA[j, c, i] = buf[q + (1 + c) * T]
                CC[j, c, i] = buf[q + (4 + c) * T]
    for c in range(6):
        for i in range(a_lo, a_hi):
            PKT[c, i] = LH[k_done % Dl, c, IP[L.RUN, i]]
    for i in range(a_lo, a_hi):
        PKT[6, i] = k_done * dt


def _control(buf, b, t, k, rate_limited, steady, dt):  # type: ignore[no-untyped-def]
    """One lane loop: ω, funnel (7), transformed error (8), RBF basis, actor output, control
    law (working design of 22), actuator limits, U, cost and the metrics of step k."""
    tb = buf[b:b + (NODES + NB * NN) * T]
    kf = float(k)
    for l in range(T):
        rho = tb[RHO * T + l]
        mu_inf = tb[MU_INF * T + l]
        ex = exp(-rho * t)
        ppc = tb[PPC * T + l] != 0.0
        w0 = tb[X * T + l] - tb[LEAD * T + l] - tb[OFF * T + l]
        w1 = tb[Y * T + l] - tb[(LEAD + 1) * T + l] - tb[(OFF + 1) * T + l]
        w2 = tb[Z * T + l] - tb[(LEAD + 2) * T + l] - tb[(OFF + 2) * T + l]
        dmu = (tb[MU0 * T + l] - mu_inf) * ex
        z0 = dmu + mu_inf
        zd0 = -rho * dmu
        dmu = (tb[(MU0 + 1) * T + l] - mu_inf) * ex
        z1 = dmu + mu_inf
        zd1 = -rho * dmu
        dmu = (tb[(MU0 + 2) * T + l] - mu_inf) * ex
        z2 = dmu + mu_inf
        zd2 = -rho * dmu
        et0, nu0, _ = transform(w0, z0)
        et1, nu1, _ = transform(w1, z1)
        et2, nu2, _ = transform(w2, z2)
        e0 = et0 if ppc else w0
        e1 = et1 if ppc else w1
        e2 = et2 if ppc else w2
        nu0 = nu0 if ppc else 1.0
        nu1 = nu1 if ppc else 1.0
        nu2 = nu2 if ppc else 1.0
        # basis, s = ‖φ‖², actor output χ̂_aᵀφ (rbf.basis3, control_position)
        s = 0.0
        o0 = 0.0
        o1 = 0.0
        o2 = 0.0
        for j in range(NN):
            q = (NODES + NB * j) * T + l
            f = node3(e0, e1, e2, tb[q + 7 * T], tb[q + 8 * T], tb[q + 9 * T], tb[q + 10 * T])
            tb[q] = f
            s += f * f
            o0 += tb[q + T] * f
            o1 += tb[q + 2 * T] * f
            o2 += tb[q + 3 * T] * f
        tb[SS * T + l] = s
        ee = e0 * e0 + e1 * e1 + e2 * e2
        sa = s * tb[IA2 * T + l]
        gain = tb[GC * T + l] + tb[PH * T + l] * sa
        rl = tb[RL * T + l] != 0.0
        o0 = o0 if rl else 0.0
        o1 = o1 if rl else 0.0
        o2 = o2 if rl else 0.0
        tb[O * T + l] = o0
        tb[(O + 1) * T + l] = o1
        tb[(O + 2) * T + l] = o2
        ux = correction(e0, nu0, gain, o0, w0, zd0, z0, ppc)
        uy = correction(e1, nu1, gain, o1, w1, zd1, z1, ppc)
        uz = correction(e2, nu2, gain, o2, w2, zd2, z2, ppc)
        lvx = tb[LVX * T + l]
        lvy = tb[LVY * T + l]
        lvz = tb[LVZ * T + l]
        v_cmd, psi_cmd, th_cmd = velocity_command(
            ux, uy, uz, lvx, lvy, lvz, tb[CH * T + l], tb[SH * T + l],
            tb[(LEAD + 3) * T + l], tb[V * T + l], tb[PSI * T + l],
            tb[AMIN * T + l], tb[AMAX * T + l],
            tb[CRS * T + l], tb[VRT * T + l], tb[VMIN * T + l],
            tb[VMAX * T + l], tb[PMAX * T + l], tb[KVE * T + l])
        v_cmd, psi_cmd, th_cmd = limits_scalar(
            v_cmd, psi_cmd, th_cmd, tb[VC * T + l], tb[PC * T + l],
            tb[TC * T + l], rate_limited, tb[CVMIN * T + l], tb[CVMAX * T + l],
            tb[CPMAX * T + l], tb[RV * T + l], tb[RPSI * T + l],
            tb[RTH * T + l], dt)
        tb[VC * T + l] = v_cmd
        tb[PC * T + l] = psi_cmd
        tb[TC * T + l] = th_cmd
        uu = velocity_error_sq(v_cmd, psi_cmd, th_cmd, lvx, lvy, lvz)
        vcost = e0 * e0 + e1 * e1 + e2 * e2 + uu
        tb[UU * T + l] = uu
        tb[VCOST * T + l] = vcost
        tb[DRIVE * T + l] = ee * sa
        tb[W * T + l] = w0
        tb[(W + 1) * T + l] = w1
        tb[(W + 2) * T + l] = w2
        tb[ZE * T + l] = z0
        tb[(ZE + 1) * T + l] = z1
        tb[(ZE + 2) * T + l] = z2
        tb[E * T + l] = e0
        tb[(E + 1) * T + l] = e1
        tb[(E + 2) * T + l] = e2
        # metrics on the true error, which is the measured one here (no sensor faults); the
        # true error's transform is et (the controller's e unless the kind is NO_PPC)
        w2s, was, e2s, eas, q2s, qas, rmax, rmax_m, viol, bad = error_terms(
            w0, w1, w2, w0, w1, w2, z0, z1, z2, et0, et1, et2, mu_inf,
            tb[(ACC + L.A_MAX_RATIO) * T + l], tb[(ACC + L.A_MAX_RATIO_MEAS) * T + l])
        tb[(ACC + L.A_MAX_RATIO) * T + l] = rmax
        tb[(ACC + L.A_MAX_RATIO_MEAS) * T + l] = rmax_m
        tb[(ACC + L.A_W2) * T + l] += w2s
        tb[(ACC + L.A_WABS) * T + l] += was
        tb[(ACC + L.A_E2) * T + l] += e2s
        tb[(ACC + L.A_EABS) * T + l] += eas
        tb[(ACC + L.A_Q2) * T + l] += q2s
        tb[(ACC + L.A_QABS) * T + l] += qas
        tb[(ACC + L.A_N) * T + l] += 1.0
        if steady:
            tb[(ACC + L.A_STEADY) * T + l] += w2s
            tb[(ACC + L.A_STEADY + 1) * T + l] += was
            tb[(ACC + L.A_STEADY + 2) * T + l] += e2s
            tb[(ACC + L.A_STEADY + 3) * T + l] += eas
            tb[(ACC + L.A_STEADY + 4) * T + l] += q2s
            tb[(ACC + L.A_STEADY + 5) * T + l] += qas
            tb[(ACC + L.A_N_STEADY) * T + l] += 1.0
        nv = tb[(ACC + L.A_VIOL) * T + l]
        tb[(ACC + L.A_VIOL) * T + l] = nv + 1.0 if viol else nv
        lb = tb[(ACC + L.A_LAST_BAD) * T + l]
        tb[(ACC + L.A_LAST_BAD) * T + l] = kf if bad else lb


def _integrate(buf, b, dt):  # type: ignore[no-untyped-def]
    """One lane loop: energy and cost, adaptive law (28), RK4 plant step (1)-(2) and the
    learning laws (21), (23) for held φ (actor_critic.learn_step_at)."""
    tb = buf[b:b + (NODES + NB * NN) * T]
    for l in range(T):
        tb[(ACC + L.A_ENERGY) * T + l] += tb[UU * T + l] * dt
        tb[(ACC + L.A_COST) * T + l] += tb[VCOST * T + l] * dt
        ph = adaptive_step(tb[PH * T + l], tb[DRIVE * T + l], tb[GB * T + l], dt,
                           tb[DECAY * T + l])
        tb[PH * T + l] = ph
        wx = tb[WIND * T + l]
        wy = tb[(WIND + 1) * T + l]
        wz = tb[(WIND + 2) * T + l]
        nx, ny, nz, nv, npsi, nth = follower_rk4(
            tb[X * T + l], tb[Y * T + l], tb[Z * T + l], tb[V * T + l],
            tb[PSI * T + l], tb[TH * T + l], tb[VC * T + l],
            tb[PC * T + l], tb[TC * T + l], tb[ETA * T + l],
            tb[(ETA + 1) * T + l], tb[(ETA + 2) * T + l], dt,
            wx, wy, wz, wx, wy, wz, wx, wy, wz)
        tb[X * T + l] = nx
        tb[Y * T + l] = ny
        tb[Z * T + l] = nz
        tb[V * T + l] = nv
        tb[PSI * T + l] = npsi
        tb[TH * T + l] = nth
        tb[FIN * T + l] = nx + ny + nz + nv + npsi + nth + ph
        s = tb[SS * T + l]
        move = not s <= 0.0
        ea, ec, inv = learn_factors(s, tb[KA * T + l], tb[KC * T + l], dt)
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j in range(NN):
            q = (NODES + NB * j) * T + l
            f = tb[q]
            a0 += f * tb[q + T]
            a1 += f * tb[q + 2 * T]
            a2 += f * tb[q + 3 * T]
            c0 += f * tb[q + 4 * T]
            c1 += f * tb[q + 5 * T]
            c2 += f * tb[q + 6 * T]
        da0, dc0 = _learn_delta(a0, c0, inv, ea, ec)
        da1, dc1 = _learn_delta(a1, c1, inv, ea, ec)
        da2, dc2 = _learn_delta(a2, c2, inv, ea, ec)
        for j in range(NN):
            q = (NODES + NB * j) * T + l
            f = tb[q]
            for c in range(3):
                da = da0 if c == 0 else (da1 if c == 1 else da2)
                dc = dc0 if c == 0 else (dc1 if c == 1 else dc2)
                wa = tb[q + (1 + c) * T]
                wc = tb[q + (4 + c) * T]
                tb[q + (1 + c) * T] = wa + f * da if move else wa
                tb[q + (4 + c) * T] = wc + f * dc if move else wc


def _log(buf, b, nl, nodes, LOG, j, i0):  # type: ignore[no-untyped-def]
    """Log sample j of the tile's lanes (agents i0 …), as the general kernel does."""
    for l in range(nl):
        i = i0 + l
        for c in range(6):
            LOG[j, c, i] = buf[b + c * T + l]
        LOG[j, 6, i] = buf[b + VC * T + l]
        LOG[j, 7, i] = buf[b + PC * T + l]
        LOG[j, 8, i] = buf[b + TC * T + l]
        na = 0.0
        nc = 0.0
        for jj in range(nodes):
            q = b + (NODES + NB * jj) * T + l
            sa = 0.0
            sc = 0.0
            for c in range(3):
                wa = buf[q + (1 + c) * T]
                wc = buf[q + (4 + c) * T]
                na += wa * wa
                nc += wc * wc
                sa += wa
                sc += wc
            LOG[j, L.NLOG_FIXED + jj, i] = sa / 3.0
            LOG[j, L.NLOG_FIXED + nodes + jj, i] = sc / 3.0
        for c in range(3):
            LOG[j, 9 + c, i] = buf[b + (W + c) * T + l]
            LOG[j, 12 + c, i] = buf[b + (ZE + c) * T + l]
            LOG[j, 15 + c, i] = buf[b + (E + c) * T + l]
        LOG[j, 18, i] = buf[b + PH * T + l]
        LOG[j, 19, i] = math.sqrt(na)
        LOG[j, 20, i] = math.sqrt(nc)
        LOG[j, 21, i] = buf[b + VCOST * T + l]
        o0 = buf[b + O * T + l]
        o1 = buf[b + (O + 1) * T + l]
        o2 = buf[b + (O + 2) * T + l]
        LOG[j, 22, i] = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)


#: seconds to wait for a lane loop the helper is compiling (one takes ≈ 0.1–2 s) before
#: compiling it here instead: a helper that hangs must not hang this process
HELPER_PATIENCE = 120.0
#: the lane loops in the order a helper process compiles them on a cold cache (largest
#: first, `ppcrl.core.precompile`) while this process compiles the kernel and then works
#: through the same list from the other end; each side loads from the cache what the
#: other has finished, so the two meet in the middle
ORDER = ("_control", "_integrate", "_gather", "_leader_step", "_scatter", "_log",
         "_leader_velocity", "_separation", "_finite")
_VARIANTS: dict = {}
_BUILD_LOCK = threading.Lock()


def tiles_for(nodes: int, lanes: int = T) -> Callable[..., Any]:
    """The tile kernel for an RBF of `nodes` nodes with tiles of `lanes` lanes (T, or
    SMALL_T for small batches): `advance(*args, groups) -> resume` (the arguments of
    `advance_tiles` without F). Compiled on first use, cached.

    Each variant's functions get their own names, hence their own entries in Numba's
    on-disk cache (keyed by the Python function, not by its globals).
    """
    key = (int(nodes), int(lanes))
    with _BUILD_LOCK:  # the driver's threads may ask for a new variant at the same time
        if key not in _VARIANTS:
            _VARIANTS[key] = _Variant(*key)
    return _VARIANTS[key]


def compile_lanes(nodes: int, lanes: int, names: tuple[str, ...]) -> None:
    """Compile (into the on-disk cache) the named lane loops of the (nodes, lanes) variant."""
    v = _Variant(nodes, lanes)
    for name in names:
        address_of(v.lanes[name], *_TYPES[name])


class _Variant:
    """Compile-on-first-call copies of the tile functions with NN = nodes, T = lanes."""

    def __init__(self, nodes: int, lanes: int) -> None:
        if lanes not in (T, SMALL_T):
            raise ValueError(f"lanes: must be {T} or {SMALL_T}, not {lanes}")
        glb = dict(globals())
        glb["NN"] = nodes
        glb["T"] = lanes
        glb["MIN_AGENTS"] = MIN_AGENTS if lanes == T else 1
        suffix = f"_n{nodes}" if lanes == T else f"_n{nodes}_t{lanes}"

        def copy(name: str) -> types.FunctionType:
            src = globals()[name]
            fn = types.FunctionType(src.__code__, glb, f"{name}{suffix}")
            fn.__qualname__ = f"{name}{suffix}"
            fn.__doc__ = src.__doc__
            return fn

        glb["_lane"] = njit(cache=True, nogil=True, error_model="numpy",
                            inline="always")(copy("_lane"))
        self.lanes = {name: _lanes(copy(name)) for name, _, _ in _BY_ADDRESS}
        self.nodes = nodes
        self.lanes_per_tile = lanes
        self.kernel = _kernel(copy("advance_tiles"))
        self.addresses: tuple[int, ...] | None = None
        self._lock = threading.Lock()

    def __call__(self, *args: Any) -> Any:
        if self.addresses is None:
            with self._lock:
                if self.addresses is None:
                    self._prepare(args)
        work = self.scratch(args[8][3], args[-1])
        self.kernel(*args, self.addresses, work)
        return work[0]

    def scratch(self, RIP: np.ndarray, groups: np.ndarray) -> tuple:
        """The kernel's work arrays for these groups (see `advance_tiles`)."""
        first = RIP[L.R_FIRST]
        ends = first[groups[1:] - 1] + RIP[L.R_COUNT][groups[1:] - 1]
        most = int((ends - first[groups[:-1]]).max(initial=0))
        runs = int(np.diff(groups).max(initial=0))
        lanes = self.lanes_per_tile
        tiles = -(-most // lanes)
        return (np.empty(groups.shape[0] - 1, dtype=np.int64),
                np.zeros(tiles * rows(self.nodes) * lanes),
                np.empty(-(-runs // lanes) * NRR * lanes),
                np.empty(most, dtype=np.int64), np.empty(tiles * lanes, dtype=np.int64),
                np.empty(runs, dtype=np.bool_), np.empty(tiles * lanes),
                np.empty(runs, dtype=np.int64))

    def _prepare(self, args: tuple) -> None:
        """Compile (or load) the kernel and the lane loops; on a cold cache with two or
        more cores, with a helper process working through `ORDER` meanwhile."""
        helper = None
        first = ORDER[0]
        if available_cores() > 1 and not _cached(self.lanes[first], _TYPES[first][0]):
            helper = _Helper.start(self.nodes, self.lanes_per_tile)
        enabled = gc.isenabled()
        gc.disable()  # the compiler makes many short-lived objects: ≈ 6 % faster
        try:
            work = self.scratch(args[8][3], args[-1])
            self.kernel.compile((*(typeof(a) for a in args),
                                 nbt.UniTuple(_I, len(_BY_ADDRESS)), typeof(work)))
            addresses = {}
            for name in reversed(ORDER):  # compiled here, or loaded if the helper was first
                if helper is not None:
                    helper.wait_for(name)
                addresses[name] = address_of(self.lanes[name], *_TYPES[name])
        finally:
            if enabled:
                gc.enable()
            if helper is not None:  # what it is still compiling, this process has done
                helper.stop()
        self.addresses = tuple(addresses[name] for name, _, _ in _BY_ADDRESS)


def available_cores() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _cached(dispatcher: Any, argtypes: tuple) -> bool:
    """Whether Numba's on-disk cache holds `dispatcher` for `argtypes` (private API; if
    it is not there, say yes: no helper process)."""
    try:
        return dispatcher._cache.load_overload(argtypes, dispatcher.targetctx) is not None
    except AttributeError:  # pragma: no cover - another Numba layout
        return True


class _Helper:
    """The compile helper process (`ppcrl.core.precompile`) and what it has reported."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.state: dict[str, str] = {}  # lane loop → "start" or "done"
        self.closed = False
        self.changed = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    @classmethod
    def start(cls, nodes: int, lanes: int) -> "_Helper | None":
        """Start it on ORDER for the (nodes, lanes) variant; None if it cannot start."""
        try:
            process = subprocess.Popen(
                [sys.executable, "-m", "ppcrl.core.precompile", str(nodes), str(lanes), *ORDER],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                text=True)
        except OSError:  # pragma: no cover - then this process compiles them itself
            return None
        return cls(process)

    def _read(self) -> None:
        try:
            for line in self.process.stdout or ():
                word, _, name = line.strip().partition(" ")
                with self.changed:
                    self.state[name] = word
                    self.changed.notify_all()
        finally:
            with self.changed:
                self.closed = True
                self.changed.notify_all()

    def wait_for(self, name: str, timeout: float = HELPER_PATIENCE) -> None:
        """If the helper is compiling `name`, wait until it is done, has stopped, or
        `timeout` seconds have passed (then this process compiles it itself)."""
        deadline = time.monotonic() + timeout
        with self.changed:
            while self.state.get(name) == "start" and not self.closed:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return
                self.changed.wait(left)

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
