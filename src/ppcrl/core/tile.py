"""The compiled driver of the closed loop: agents in tiles of `T` lanes, one step each.

`advance_tiles` advances groups of consecutive runs over a chunk of steps. A group's
flying agents are copied into one flat buffer of records (`ppcrl.core.record`) laid out
as [tile][row][lane] with a compile-time lane count `T`: row R of lane l of the tile at
base b is `buf[b + R*T + l]`. Each lane loop below is "for every lane: one phase of the
step" (`ppcrl.core.step`), so LLVM proves the lanes independent and vectorizes it
(AVX2/AVX-512); every function the step calls is scalar, branch-free and inlined,
elementary functions included (`ppcrl.core.libm`). The node count `NN` and the switches
`FAULTS` and `LITERAL` are compile-time constants of each variant (`ppcrl.core.variants`).

Per step: (1) per run: leader history and log (and, with faults, the wind at t, t + dt/2,
t + dt), exact separation, segment targets; one lane loop for the leaders' velocities,
copied to their agents' records; (2) per tile: the fault pre-step (`measure`, faults
only), `control`, the log, `learn` and `plant_step`; (3) the divergence check (one vector
test per tile), the leaders' RK4 steps and, with faults, the turbulence update.

Lost followers and diverged runs leave the tiles: the chunk is cut at the step a follower
is lost or after the step a run turned non-finite, the buffer is written back and the
flying agents are gathered again. A lane never computes for an agent that does not fly,
so the lane loops need no masks.
"""

import math
from typing import Any

from ppcrl.core import layout as L
from ppcrl.core.agent import load, store
from ppcrl.core.controller import leader_velocity
from ppcrl.core.libm import exp, sin, sincos
from ppcrl.core.plant import leader_rk4
from ppcrl.core.record import (
    D0,
    FIN,
    LEAD,
    LPRATE,
    LRATE,
    LVX,
    NB,
    NODES,
    PSI,
    SB1,
    SB2,
    SN1,
    SN2,
    TH,
    TRUE_LEAD,
    V,
    X,
    Y,
    Z,
)
from ppcrl.core.rng import normal, uniform
from ppcrl.core.step import (
    control,
    draws,
    learn,
    log_sample,
    measure,
    packet_velocity,
    plant_step,
)

#: lanes per tile (a compile-time constant: it is what makes row distances known)
T = 64

#: lanes per tile of the variant for small batches (fewer than T agents): one AVX-512
#: vector, so that a lone run is not mostly padding
SMALL_T = 8

#: runs of at most this many agents (within one tile) get the vectorized exact separation
SEP_LANES = 8

#: compile-time constants of a variant (`ppcrl.core.variants` sets them per copy): RBF
#: node count (the loops over nodes unroll inside the lane loops), fault pre-step, literal law
NN = 7
FAULTS = False
LITERAL = False

# ---- rows of a run tile (one lane per run)
R_LS = 0  # leader state, 6 rows
R_VT, R_RATE, R_THT, R_KV, R_KTH = 6, 7, 8, 9, 10  # segment targets, hold rates
R_LV = 11  # leader velocity (3 rows), cos and sin of its course: same order as LVX … SH
NRR = 16


def advance_tiles(
    k0,
    k1,
    n,
    dt,
    steady_from,
    log_every,
    sep_every,
    params,
    state,
    acc,
    logs,
    groups,
    F,
    scratch,
):
    """Advance steps k0 … k1−1 of each group (k = n: metrics and log only).

    F: the addresses of the compiled lane loops (`ppcrl.core.variants`): the kernel calls
    them through these instead of linking their code in. scratch: the work arrays, sized
    for the largest group by `ppcrl.core.variants.scratch` (allocated in Python).
    """
    _, _, _, _, _, _, _, agents_all, lfirst, lcount, live, _, _ = scratch
    P, RIP = params.P, params.RIP
    ALIVE = state.ALIVE
    ACC_, RACC = acc
    cfg = (n, dt, steady_from, log_every, sep_every)
    for g in range(groups.shape[0] - 1):
        g0 = groups[g]
        g1 = groups[g + 1]
        nr = g1 - g0
        k = k0
        while k < k1:
            # followers lost at step k leave; the flying agents of live runs get lanes
            t = k * dt
            m = 0
            for r in range(g0, g1):
                rr = r - g0
                live[rr] = RACC[L.R_DIV_STEP, r] < 0
                lfirst[rr] = m
                if live[rr]:
                    first = RIP[L.R_FIRST, r]
                    for i in range(first, first + RIP[L.R_COUNT, r]):
                        if ALIVE[i] == 1.0 and t >= P[L.LOST_AT, i]:
                            ALIVE[i] = 0.0
                            ACC_[L.A_LOST_T, i] = t
                        if ALIVE[i] == 1.0:
                            agents_all[m] = i
                            m += 1
                lcount[rr] = m - lfirst[rr]
            # the chunk ends at the next loss
            k_end = k1
            for li in range(m):
                lost_at = P[L.LOST_AT, agents_all[li]]
                if lost_at < k_end * dt:
                    kl = k + 1
                    while kl < k_end and kl * dt < lost_at:
                        kl += 1
                    k_end = kl
            if not live[:nr].any():
                break
            k = _segment_at(F, k, k_end, cfg, params, state, acc, logs, g0, nr, m, scratch, F)
            if k > n:
                break


def _segment(k0, k1, cfg, params, state, acc, logs, g0, nr, m, scratch, F):
    """Steps k0 … k1−1 of the m agents scratch's `agents[:m]` of runs g0 … g0+nr−1 (their
    lanes lfirst[r]…, lcount[r] each; live[r]: not diverged); stops after a step at which a
    run turned non-finite. Returns the next step to do. cfg: (n, dt, steady_from,
    log_every, sep_every) as `advance_tiles` takes them."""
    n, dt, steady_from, log_every, sep_every = cfg
    (
        whole,
        rbuf_all,
        pos_all,
        ahead_all,
        sep_all,
        sepm_all,
        seg_all,
        agents,
        lfirst,
        lcount,
        live,
        near,
        tile_draws,
    ) = scratch
    nrow = NODES + NB * NN
    P, IP, RP, RIP, SEG, centres, widths, EDGE, EDGEI = params
    S, CA, CC, PH_, CMD, NAV, PKT, ALIVE, MH, LS, GUST, LH, RW, EPKT, AH = state
    ACC_, RACC = acc
    LOG, LLOG = logs
    Dl = LH.shape[0]
    ntile = (m + T - 1) // T
    buf = whole[: ntile * nrow * T]
    _gather_at(
        F, buf, nrow, agents, m, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres, widths, dt
    )
    # the group's leaders, one lane per run
    nrt = (nr + T - 1) // T
    rbuf = rbuf_all[: nrt * NRR * T]
    rbuf[:] = 0.0
    for rr in range(nr):
        r = g0 + rr
        q = _lane(rr, NRR)
        for c in range(6):
            rbuf[q + (R_LS + c) * T] = LS[c, r]
        rbuf[q + R_KV * T] = RP[L.LEAD_KV, r]
        rbuf[q + R_KTH * T] = RP[L.LEAD_KTH, r]
        seg = 0  # the last segment started by t = k0 dt (starts are sorted, see below)
        for sidx in range(RIP[L.R_NSEG, r]):
            if SEG[sidx, L.SEG_START, r] <= k0 * dt + 1e-9:
                seg = sidx
        seg_all[rr] = seg
        rbuf[q + R_VT * T] = SEG[seg, L.SEG_SPEED, r]
        rbuf[q + R_RATE * T] = SEG[seg, L.SEG_RATE, r]
        rbuf[q + R_THT * T] = SEG[seg, L.SEG_PITCH, r]
    pos = pos_all[:m]
    for li in range(m):
        pos[li] = _lane(li, nrow)
    # exact separation, vectorized for runs of at most SEP_LANES agents inside one tile:
    # each lane keeps the least squared distance to the next `ahead[lane]` lanes (the
    # rest of its run) over the segment's steps, and each run takes the square root of
    # its lanes' minimum when the segment ends: the min over steps of √(min over pairs)
    # exactly (√ is monotonic and correctly rounded, a minimum does not depend on order).
    # Other runs keep a list of near pairs (`_near_min2`), rebuilt when it may miss one.
    ahead = ahead_all[: ntile * T]
    ahead[:] = 0
    lanes_sep = sep_all[:nr]
    lanes_sep[:] = False
    reach = 0
    for rr in range(nr):
        first = lfirst[rr]
        cnt = lcount[rr]
        if 0 < cnt <= SEP_LANES and first // T == (first + cnt - 1) // T:
            lanes_sep[rr] = True
            reach = max(reach, cnt - 1)
            for a in range(cnt):
                ahead[first + a] = cnt - 1 - a
    sepm = sepm_all[: ntile * T]
    sepm[:] = math.inf
    _, _, _, near_r, _, _, near_valid = near
    near_valid[:nr] = False  # the lanes changed: every near-pair list is built anew
    near_r[:nr] = -1.0  # and from the lane order (no earlier build's order to start from)
    if FAULTS:  # which draws each tile's agents need (1: drift, 2: noise; 0: none)
        for tl in range(ntile):
            need = 0
            for li in range(tl * T, min(m, tl * T + T)):
                i = agents[li]
                if IP[L.MEAS_ON, i] == 1:
                    need |= (1 if P[L.DRIFT_SD, i] > 0.0 else 0) | (
                        2 if P[L.NOISE_SD, i] > 0.0 else 0
                    )
            tile_draws[tl] = need
    k_next = k1
    for k in range(k0, k1):
        t = k * dt
        logging = log_every > 0 and k % log_every == 0
        sep_due = k % sep_every == 0
        if sep_due and reach > 0:
            for tl in range(ntile):
                _separation_at(F, buf, tl * nrow * T, ahead, sepm, tl * T, reach)
        # ---- (1) per run: leader history and log, wind, exact separation, targets
        for rr in range(nr):
            if not live[rr]:
                continue
            r = g0 + rr
            q = _lane(rr, NRR)
            if FAULTS:
                for c in range(6):
                    LH[k % Dl, c, r] = rbuf[q + (R_LS + c) * T]
                _wind(RP, GUST, RW, r, t, dt)
            if logging:
                for c in range(6):
                    LLOG[k // log_every, c, r] = rbuf[q + (R_LS + c) * T]
            first = lfirst[rr]
            last = first + lcount[rr]
            if sep_due and not lanes_sep[rr] and last - first > 1:
                # min of squared distances, one square root (as above)
                best2 = _near_min2_at(F, buf, pos, first, last, rbuf, q, near, rr)
                RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
            # segment targets: the last segment whose start is ≤ t + 1e-9; starts are
            # sorted (the scenario schema checks it), so that index only moves forward
            seg = seg_all[rr]
            moved = False
            while seg + 1 < RIP[L.R_NSEG, r] and SEG[seg + 1, L.SEG_START, r] <= t + 1e-9:
                seg += 1
                moved = True
            if moved:
                seg_all[rr] = seg
                rbuf[q + R_VT * T] = SEG[seg, L.SEG_SPEED, r]
                rbuf[q + R_RATE * T] = SEG[seg, L.SEG_RATE, r]
                rbuf[q + R_THT * T] = SEG[seg, L.SEG_PITCH, r]
        for rt in range(nrt):
            _leader_velocity_at(F, rbuf, rt * NRR * T)
        # each agent's leader: without faults the packet is the leader's true state (its
        # position, speed, velocity, course cos/sin); with faults `measure` makes the
        # packet, and the true position goes to the metrics' rows
        for rr in range(nr):
            q = _lane(rr, NRR)
            # the leader's pitch rate, eq. (3): k_θ (θ_target − θ_r)
            prate = rbuf[q + R_KTH * T] * (rbuf[q + R_THT * T] - rbuf[q + (R_LS + 5) * T])
            for a in range(lfirst[rr], lfirst[rr] + lcount[rr]):
                pa = pos[a]
                buf[pa + LRATE * T] = rbuf[q + R_RATE * T]  # the path's, also with faults
                buf[pa + LPRATE * T] = prate
                if FAULTS:
                    for c in range(3):
                        buf[pa + (TRUE_LEAD + c) * T] = rbuf[q + (R_LS + c) * T]
                else:
                    for c in range(6 if LITERAL else 4):  # the position law needs no ψ_r, θ_r
                        buf[pa + (LEAD + c) * T] = rbuf[q + (R_LS + c) * T]
                    for c in range(5):
                        buf[pa + (LVX + c) * T] = rbuf[q + (R_LV + c) * T]
            first = lfirst[rr]
            if RP[L.SAFE_ON, g0 + rr] != 0.0 and lcount[rr] > 0:
                _barriers(buf, pos, first, first + lcount[rr], rbuf, q, RP, g0 + rr)
            if FAULTS and lcount[rr] > 0 and IP[L.NBR, agents[first]] == 1:
                _neighbours(
                    buf,
                    pos,
                    first,
                    first + lcount[rr],
                    agents,
                    g0 + rr,
                    k,
                    t,
                    dt,
                    P,
                    IP,
                    EDGE,
                    EDGEI,
                    EPKT,
                    AH,
                    LH,
                    PKT,
                    ALIVE,
                )
        # ---- (2) per tile of agents
        for tl in range(ntile):
            b0 = tl * nrow * T
            nl = min(T, m - tl * T)
            if FAULTS:
                if tile_draws[tl] != 0:
                    _draws_at(F, buf, b0, k, tile_draws[tl] & 1 != 0, tile_draws[tl] & 2 != 0)
                _measure_at(F, buf, b0, nl, agents, tl * T, k, t, dt, P, IP, PKT, NAV, MH, LH, RW)
                _packet_velocity_at(F, buf, b0)
            _pad_at(F, buf, b0, nl)
            _control_at(F, buf, b0, t, k, k > 0, k >= steady_from, dt)
            if logging:
                _log_at(F, buf, b0, nl, LOG, k // log_every, agents, tl * T)
            if k < n:
                _integrate_at(F, buf, b0, dt)
        if k >= n:
            k_next = n + 1
            break
        # ---- (3) divergence, leader step, turbulence
        diverged = False
        for tl in range(ntile):
            if _finite_at(F, buf, tl * nrow * T):
                continue
            for li in range(tl * T, min(m, tl * T + T)):
                if not math.isfinite(buf[pos[li] + FIN * T]):
                    i = agents[li]
                    ALIVE[i] = -1.0
                    RACC[L.R_DIV_STEP, IP[L.RUN, i]] = k + 1
                    diverged = True
        for rt in range(nrt):
            _leader_step_at(F, rbuf, rt * NRR * T, dt)
        if FAULTS:
            for rr in range(nr):
                if live[rr]:
                    _turbulence(RP, RIP, GUST, g0 + rr, k, dt)
        if diverged:
            k_next = k + 1
            break
    for rr in range(nr):
        if not live[rr]:
            continue
        r = g0 + rr
        q = _lane(rr, NRR)
        for c in range(6):
            LS[c, r] = rbuf[q + (R_LS + c) * T]
        if lanes_sep[rr]:
            best2 = math.inf
            for a in range(lfirst[rr], lfirst[rr] + lcount[rr]):
                best2 = min(best2, sepm[a])
            RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
    _scatter_at(F, buf, nrow, agents, m, S, CA, CC, PH_, CMD, ACC_)
    return k_next


#: a near-pair list holds the pairs closer than (1 + NEAR_SKIN) × the least distance at
#: its build; NEAR_PAIRS pairs per agent at most (more: that step is checked in full)
NEAR_SKIN = 0.5
NEAR_PAIRS = 16
#: moves per lane the insertion sort of a near-pair build may make before heap sort takes over
SORT_MOVES = 8


def _near_min2(buf, pos, first, last, rbuf, q, near, rr):
    """The least squared distance between two of lanes first … last−1 (one run; its
    leader's lane at q of rbuf), exactly, from a list of near pairs.

    The list (built here when needed, `near` = perm, ref, pairs, rlist, pstart, pcount,
    valid) holds every pair closer than R = rlist[rr] when it was built, and ref each
    agent's position relative to the leader then. Distances are translation-invariant, so
    if no agent has moved more than D relative to the leader since, a pair not on the list
    is still at least R − 2D apart: while the list's least distance is below that bound it
    is the run's least distance, else the list is built again. Building sorts the lanes by
    x (insertion sort, or heap sort when the lanes are far from x order) and sweeps them, pruning
    on the x gap alone (a squared sum never falls below one of its terms), so the minimum
    is exact, bit for bit what all pairs give.
    """
    perm, ref, pairs, rlist, pstart, pcount, valid = near
    lx = rbuf[q + R_LS * T]
    ly = rbuf[q + (R_LS + 1) * T]
    lz = rbuf[q + (R_LS + 2) * T]
    if valid[rr]:
        d2max = 0.0
        for a in range(first, last):
            pa = pos[a]
            ex = buf[pa + X * T] - lx - ref[3 * a]
            ey = buf[pa + Y * T] - ly - ref[3 * a + 1]
            ez = buf[pa + Z * T] - lz - ref[3 * a + 2]
            d2max = max(d2max, ex * ex + ey * ey + ez * ez)
        best2 = math.inf
        p0 = pstart[rr]
        for j in range(p0, p0 + pcount[rr]):
            pa = pos[pairs[2 * j]]
            pb = pos[pairs[2 * j + 1]]
            dx = buf[pa + X * T] - buf[pb + X * T]
            dy = buf[pa + Y * T] - buf[pb + Y * T]
            dz = buf[pa + Z * T] - buf[pb + Z * T]
            best2 = min(best2, dx * dx + dy * dy + dz * dz)
        bound = rlist[rr] - 2.0 * math.sqrt(d2max)
        if bound > 0.0 and best2 < bound * bound * (1.0 - 1e-9):
            return best2
    # build: lanes sorted by x, then the exact least distance by a sweep. The sort starts
    # from the last build's order (nearly right between builds; the lane order after a
    # gather, rlist < 0) and is an insertion sort while it moves at most SORT_MOVES places
    # per lane, else a heap sort (lanes far from x order): O(n log n) at worst
    if rlist[rr] < 0.0:
        for a in range(first, last):
            perm[a] = a
    budget = SORT_MOVES * (last - first)
    for a in range(first + 1, last):
        la = perm[a]
        xa = buf[pos[la] + X * T]
        b = a - 1
        while b >= first and buf[pos[perm[b]] + X * T] > xa and budget > 0:
            perm[b + 1] = perm[b]
            b -= 1
            budget -= 1
        perm[b + 1] = la
        if budget == 0:
            break
    if budget == 0:  # heap sort of perm[first:last] by x (the order is all that matters)
        n = last - first
        k = n // 2
        size = n
        while True:
            if k > 0:
                k -= 1
                root = k
            else:
                size -= 1
                if size <= 0:
                    break
                tmp = perm[first]
                perm[first] = perm[first + size]
                perm[first + size] = tmp
                root = 0
            while True:
                child = 2 * root + 1
                if child >= size:
                    break
                xc = buf[pos[perm[first + child]] + X * T]
                if child + 1 < size:
                    xd = buf[pos[perm[first + child + 1]] + X * T]
                    if xd > xc:
                        child += 1
                        xc = xd
                if buf[pos[perm[first + root]] + X * T] < xc:
                    tmp = perm[first + root]
                    perm[first + root] = perm[first + child]
                    perm[first + child] = tmp
                    root = child
                else:
                    break
    best2 = math.inf
    for a in range(first, last):
        pa = pos[perm[a]]
        for b in range(a + 1, last):
            pb = pos[perm[b]]
            dx = buf[pa + X * T] - buf[pb + X * T]
            if dx * dx >= best2:
                break
            dy = buf[pa + Y * T] - buf[pb + Y * T]
            dz = buf[pa + Z * T] - buf[pb + Z * T]
            best2 = min(best2, dx * dx + dy * dy + dz * dz)
    # the list: every pair closer than R, and the positions relative to the leader
    radius = math.sqrt(best2) * (1.0 + NEAR_SKIN)
    r2 = radius * radius
    p0 = NEAR_PAIRS * first
    cap = NEAR_PAIRS * (last - first)
    count = 0
    for a in range(first, last):
        pa = pos[perm[a]]
        for b in range(a + 1, last):
            pb = pos[perm[b]]
            dx = buf[pa + X * T] - buf[pb + X * T]
            if dx * dx >= r2:
                break
            dy = buf[pa + Y * T] - buf[pb + Y * T]
            dz = buf[pa + Z * T] - buf[pb + Z * T]
            if dx * dx + dy * dy + dz * dz < r2 and count < cap:
                pairs[2 * (p0 + count)] = perm[a]
                pairs[2 * (p0 + count) + 1] = perm[b]
                count += 1
            elif dx * dx + dy * dy + dz * dz < r2:
                count = cap + 1  # too many near pairs: no list, check in full next time
    for a in range(first, last):
        pa = pos[a]
        ref[3 * a] = buf[pa + X * T] - lx
        ref[3 * a + 1] = buf[pa + Y * T] - ly
        ref[3 * a + 2] = buf[pa + Z * T] - lz
    rlist[rr] = radius
    pstart[rr] = p0
    pcount[rr] = count
    valid[rr] = count <= cap and math.isfinite(radius) and radius > 0.0
    return best2


def _wind(RP, GUST, RW, r, t, dt):
    """The wind of run r at t, t + dt/2, t + dt into RW[:, r]: constant, turbulence state
    and the sinusoidal gust."""
    for h in range(3):
        th_ = t + 0.5 * dt * h
        for ax in range(3):
            w = RP[L.WIND + ax, r] + GUST[ax, r]
            if RP[L.GUST_A + ax, r] != 0.0:
                w += RP[L.GUST_A + ax, r] * sin(2.0 * math.pi * RP[L.GUST_F, r] * th_)
            RW[3 * h + ax, r] = w


def _velocity(buf, pa):
    """The inertial velocity (m/s) of the agent whose record is at pa (no wind)."""
    sth, cth = sincos(buf[pa + TH * T])
    spsi, cpsi = sincos(buf[pa + PSI * T])
    v = buf[pa + V * T]
    return v * cth * cpsi, v * cth * spsi, v * sth


def _barriers(buf, pos, first, last, rbuf, q, RP, r):
    """The separation filter's barriers for run r's agents (lanes first … last−1): for each
    agent a, its two nearest others j (followers and the leader) each give the half-space
    n̂ᵀV_a ≥ n̂ᵀV_j − γ (‖p‖² − d²)/(2‖p‖), p = p_a − p_j, n̂ = p/‖p‖ (the control barrier
    d/dt(‖p‖² − d²) ≥ −γ (‖p‖² − d²) with j's velocity held), written to rows SN1 … SB2
    for `step.control` to project V_d onto (`controller.barrier`; docs/safety.md). d is
    `safety.min_separation_m` plus its margin, γ `safety.filter_gain`; the positions are
    the true ones (relative navigation between the aircraft is taken as exact)."""
    d2 = RP[L.SAFE_D, r] * RP[L.SAFE_D, r]
    gam = RP[L.SAFE_G, r]
    lx = rbuf[q + R_LS * T]
    ly = rbuf[q + (R_LS + 1) * T]
    lz = rbuf[q + (R_LS + 2) * T]
    lvx = rbuf[q + R_LV * T]
    lvy = rbuf[q + (R_LV + 1) * T]
    lvz = rbuf[q + (R_LV + 2) * T]
    for a in range(first, last):
        pa = pos[a]
        ax = buf[pa + X * T]
        ay = buf[pa + Y * T]
        az = buf[pa + Z * T]
        best1 = best2 = math.inf
        n1x = n1y = n1z = n2x = n2y = n2z = 0.0
        b1 = b2 = -math.inf
        for j in range(first - 1, last):
            if j == a:
                continue
            if j < first:  # the leader
                px, py, pz = ax - lx, ay - ly, az - lz
                vx, vy, vz = lvx, lvy, lvz
            else:
                pj = pos[j]
                px = ax - buf[pj + X * T]
                py = ay - buf[pj + Y * T]
                pz = az - buf[pj + Z * T]
                vx, vy, vz = _velocity(buf, pj)
            r2 = px * px + py * py + pz * pz
            if not r2 > 0.0 or r2 >= best2:
                continue
            dist = math.sqrt(r2)
            nx, ny, nz = px / dist, py / dist, pz / dist
            b = nx * vx + ny * vy + nz * vz - gam * (r2 - d2) / (2.0 * dist)
            if r2 < best1:
                best2, n2x, n2y, n2z, b2 = best1, n1x, n1y, n1z, b1
                best1, n1x, n1y, n1z, b1 = r2, nx, ny, nz, b
            else:
                best2, n2x, n2y, n2z, b2 = r2, nx, ny, nz, b
        buf[pa + SN1 * T] = n1x
        buf[pa + (SN1 + 1) * T] = n1y
        buf[pa + (SN1 + 2) * T] = n1z
        buf[pa + SB1 * T] = b1
        buf[pa + SN2 * T] = n2x
        buf[pa + (SN2 + 1) * T] = n2y
        buf[pa + (SN2 + 2) * T] = n2z
        buf[pa + SB2 * T] = b2


def _neighbours(
    buf, pos, first, last, agents, r, k, t, dt, P, IP, EDGE, EDGEI, EPKT, AH, LH, PKT, ALIVE
):
    """The packets of run r's agents (lanes first … last−1) from their in-neighbours at
    sample k: neighbour information (`communication.information = "neighbours"`).

    What each agent sends at k goes into the history AH first: its position at k and, as
    its velocity, its estimate of the leader's (speed, course, pitch) from step k − 1 (its
    packet's; `communication.velocity = "estimate"`, a distributed observer of the leader's
    velocity) or its own (v, ψ, θ) at k ("own"). Then for agent i each in-edge e in force
    at t (E_ON ≤ t < E_OFF) delivers its source's message of sample k − d (d: i's link
    delay; the leader's true state from LH) unless the source is lost or the draw of i's
    key at (k, stream 100 + e's rank among i's in-edges) falls below i's loss probability;
    an edge that has never delivered always does. EPKT keeps what each edge last
    delivered. Over the d_i edges that have delivered, the packet is the reference point's
    estimate q_i = mean(p_j − δ_j) (the leader's δ is 0; each p_j extrapolated over its age
    when i extrapolates), the mean velocity as (speed, course, pitch), and time t: so
    ω_i = p_i − q_i − δ_i is the normalised consensus error (1/d_i) Σ_j (p_i − p_j −
    (δ_i − δ_j)) (docs/design.md). In the leader frame (estimated velocities only: the
    schema refuses "own" there) the mean slot turns with the mean velocity's course, and
    pitches with it when the slots pitch. With no edge delivered yet, the last packet
    stays (`measure` ages it).
    """
    Dh = AH.shape[0]
    Dl = LH.shape[0]
    for a in range(first, last):
        i = agents[a]
        pa = pos[a]
        own = IP[L.NBR_OWN, i] == 1
        for c in range(3):
            AH[k % Dh, c, i] = buf[pa + (X + c) * T]
            AH[k % Dh, 3 + c, i] = buf[pa + (V + c) * T] if own else PKT[3 + c, i]
    for a in range(first, last):
        i = agents[a]
        dl = IP[L.LEAD_DELAY, i]
        ks = k - dl if k >= dl else 0
        lossp = P[L.LOSS_P, i]
        extrap = IP[L.EXTRAP, i] == 1
        e1 = IP[L.EDGE_FIRST, i]
        w = 0.0
        px = py = pz = vx = vy = vz = df = dr = du = 0.0
        for e in range(e1, e1 + IP[L.EDGE_COUNT, i]):
            if not (EDGE[L.E_ON, e] <= t + 1e-9 and t + 1e-9 < EDGE[L.E_OFF, e]):
                continue
            src = EDGEI[L.E_SRC, e]
            got = src < 0 or ALIVE[src] == 1.0
            if got and lossp > 0.0 and EPKT[6, e] >= 0.0:
                got = uniform(IP[L.KEY, i], k, 100 + (e - e1)) >= lossp
            if got:
                for c in range(6):
                    EPKT[c, e] = LH[ks % Dl, c, r] if src < 0 else AH[ks % Dh, c, src]
                EPKT[6, e] = ks * dt
            if EPKT[6, e] < 0.0:
                continue
            ex, ey, ez = leader_velocity(EPKT[3, e], EPKT[4, e], EPKT[5, e])
            age = t - EPKT[6, e] if extrap else 0.0
            px += EPKT[0, e] + age * ex
            py += EPKT[1, e] + age * ey
            pz += EPKT[2, e] + age * ez
            vx += ex
            vy += ey
            vz += ez
            if src >= 0:
                df += P[L.OFF, src]
                dr += P[L.OFF + 1, src]
                du += P[L.OFF + 2, src]
            w += 1.0
        if w == 0.0:
            continue
        inv = 1.0 / w
        vx *= inv
        vy *= inv
        vz *= inv
        tx = df * inv
        ty = dr * inv
        tz = du * inv
        if P[L.FRAME, i] != 0.0:  # the mean slot turns with the mean course (and pitch)
            hn = math.sqrt(vx * vx + vy * vy)
            ch = vx / hn if hn > 0.0 else 1.0
            sh = vy / hn if hn > 0.0 else 0.0
            f = tx
            if P[L.FRAME, i] == 2.0:
                sp = math.sqrt(hn * hn + vz * vz)
                cth = hn / sp if sp > 0.0 else 1.0
                sth = vz / sp if sp > 0.0 else 0.0
                f = tx * cth - tz * sth
                tz = tx * sth + tz * cth
            tx = f * ch - ty * sh
            ty = f * sh + ty * ch
        PKT[0, i] = px * inv - tx
        PKT[1, i] = py * inv - ty
        PKT[2, i] = pz * inv - tz
        PKT[3, i] = math.sqrt(vx * vx + vy * vy + vz * vz)
        PKT[4, i] = math.atan2(vy, vx)
        PKT[5, i] = math.atan2(vz, math.sqrt(vx * vx + vy * vy))
        PKT[6, i] = t


def _turbulence(RP, RIP, GUST, r, k, dt):
    """One step of run r's first-order filtered-noise gust state."""
    tau = RP[L.TURB_TAU, r]
    if tau > 0.0:
        dec = exp(-dt / tau)
        for ax in range(3):
            sd = RP[L.TURB_SD + ax, r] * math.sqrt(1.0 - dec * dec)
            GUST[ax, r] = GUST[ax, r] * dec + sd * normal(RIP[L.R_KEY, r], k, 30 + ax)


# ---- lane loops: each compiled on its own and called by address (`ppcrl.core.variants`)


def _control(buf, b, t, k, rate_limited, steady, dt):
    """Step phase 2 on every lane of the tile at b."""
    tb = buf[b : b + (NODES + NB * NN) * T]
    kf = float(k)
    for l in range(T):
        control(tb, l, T, t, kf, rate_limited, steady, dt)


def _integrate(buf, b, dt):
    """Step phase 4 on every lane: learning, then the plant."""
    tb = buf[b : b + (NODES + NB * NN) * T]
    for l in range(T):
        learn(tb, l, T, dt)
        plant_step(tb, l, T, dt, D0, D0 + 3 if FAULTS else D0, D0 + 6 if FAULTS else D0)


def _measure(buf, b, nl, agents, o, k, t, dt, P, IP, PKT, NAV, MH, LH, RW):
    """Step phase 1 (faults) on the tile's nl agents (agents[o + l])."""
    for l in range(nl):
        i = agents[o + l]
        measure(buf, b + l, T, i, IP[L.RUN, i], k, t, dt, P, IP, PKT, NAV, MH, LH, RW)


def _draws(buf, b, k, drift, noise):
    """Step phase 1, the draws (faults), on every lane."""
    tb = buf[b : b + (NODES + NB * NN) * T]
    for l in range(T):
        draws(tb, l, T, k, drift, noise)


def _packet_velocity(buf, b):
    """Step phase 1, vectorized part (faults), on every lane: the packet's velocity."""
    tb = buf[b : b + (NODES + NB * NN) * T]
    for l in range(T):
        packet_velocity(tb, l, T)


def _pad(buf, b, nl):
    """The step's inputs of the padding lanes nl … T−1: those of the tile's first lane (the
    padding computes that agent's step again and is never read back)."""
    for l in range(nl, T):
        for c in range(LEAD, D0 + 9):
            buf[b + c * T + l] = buf[b + c * T]


def _separation(buf, b, ahead, sepm, o, reach):
    """sepm[o + l] becomes the least of itself and the squared distances from lane l to
    lanes l + 1 … l + ahead[o + l]; `reach` ≥ every ahead[·] of the tile."""
    tb = buf[b : b + 4 * T]
    sm = sepm[o : o + T]
    ah = ahead[o : o + T]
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


def _finite(buf, b):
    """Whether every lane's finiteness probe (row FIN) of the tile at b is finite."""
    bad = False
    for l in range(T):
        bad |= not math.isfinite(buf[b + FIN * T + l])
    return not bad


def _leader_velocity(rbuf, b):
    """One lane loop over runs: leader velocity and the cos/sin of its course."""
    tb = rbuf[b : b + NRR * T]
    for l in range(T):
        lvx, lvy, lvz = leader_velocity(
            tb[(R_LS + 3) * T + l], tb[(R_LS + 4) * T + l], tb[(R_LS + 5) * T + l]
        )
        sh, ch = sincos(tb[(R_LS + 4) * T + l])
        tb[R_LV * T + l] = lvx
        tb[(R_LV + 1) * T + l] = lvy
        tb[(R_LV + 2) * T + l] = lvz
        tb[(R_LV + 3) * T + l] = ch
        tb[(R_LV + 4) * T + l] = sh


def _leader_step(rbuf, b, dt):
    """One lane loop over runs: the leader's RK4 step (3) with its segment targets."""
    tb = rbuf[b : b + NRR * T]
    for l in range(T):
        nx, ny, nz, nv, npsi, nth = leader_rk4(
            tb[R_LS * T + l],
            tb[(R_LS + 1) * T + l],
            tb[(R_LS + 2) * T + l],
            tb[(R_LS + 3) * T + l],
            tb[(R_LS + 4) * T + l],
            tb[(R_LS + 5) * T + l],
            tb[R_VT * T + l],
            tb[R_RATE * T + l],
            tb[R_THT * T + l],
            tb[R_KV * T + l],
            tb[R_KTH * T + l],
            dt,
        )
        tb[R_LS * T + l] = nx
        tb[(R_LS + 1) * T + l] = ny
        tb[(R_LS + 2) * T + l] = nz
        tb[(R_LS + 3) * T + l] = nv
        tb[(R_LS + 4) * T + l] = npsi
        tb[(R_LS + 5) * T + l] = nth


def _lane(li, nrow):
    """Index of row 0 of lane li (of a group's lanes) in a buffer of nrow-row tiles."""
    return (li // T) * nrow * T + li % T


def _gather(buf, nrow, agents, m, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres, widths, dt):
    """Load agents[:m] into the tile buffer, one record per lane (`ppcrl.core.agent.load`).
    The lanes of the last tile beyond m hold copies of that tile's first agent: computed
    with the rest, never read back."""
    for li in range((m + T - 1) // T * T):
        i = agents[li] if li < m else agents[(li // T) * T]
        load(
            buf,
            _lane(li, nrow),
            T,
            i,
            P,
            IP,
            RP,
            S,
            CA,
            CC,
            PH_,
            CMD,
            ACC_,
            GUST,
            centres,
            widths,
            dt,
        )


def _scatter(buf, nrow, agents, m, S, CA, CC, PH_, CMD, ACC_):
    """Store the tile buffer's m records back into the batch arrays."""
    for li in range(m):
        store(buf, _lane(li, nrow), T, agents[li], S, CA, CC, PH_, CMD, ACC_)


def _log(buf, b, nl, LOG, j, agents, o):
    """Log sample j of the tile's nl lanes (agents[o + l])."""
    for l in range(nl):
        log_sample(buf, b + l, T, LOG, j, agents[o + l])


def _unbound(*args: Any) -> Any:
    """Placeholder of the by-address calls: `ppcrl.core.variants` binds each name_at to an
    intrinsic that calls the compiled lane loop `name` through the address tuple F."""
    raise RuntimeError("the tile driver runs only as a compiled variant (ppcrl.core.variants)")


_control_at = _integrate_at = _measure_at = _pad_at = _leader_velocity_at = _unbound
_packet_velocity_at = _draws_at = _unbound
_leader_step_at = _separation_at = _finite_at = _gather_at = _scatter_at = _log_at = _unbound
_near_min2_at = _segment_at = _unbound
