"""Load one agent's record from the batch arrays, and store it back.

Every driver is "load → step → store" around `ppcrl.core.step`: the tile driver loads each
lane of a tile (`buf`, p = the lane, s = T), the interpreted baselines a one-agent record
(p = 0, s = 1). The record's rows are `ppcrl.core.record`'s; the batch arrays' rows are
`ppcrl.core.layout`'s.
"""

import math

from ppcrl.core import layout as L
from ppcrl.core.jit import jit_internal
from ppcrl.core.kinds import ACTOR_GAIN, PPC_ON
from ppcrl.core.libm import exp, f64_from_bits
from ppcrl.core.rbf import node_gain
from ppcrl.core.record import (
    A2,
    ACC,
    AG,
    COPIED,
    COPIED_RUN,
    D0,
    DECAY,
    IA2,
    KEY,
    KVE,
    MEAS,
    N_ACTOR,
    N_CENTRE,
    N_CRITIC,
    N_GAIN,
    NB,
    NODES,
    NSTATE,
    PH,
    PPC,
    SB1,
    SB2,
    SN1,
    SN2,
    TRUE_LEAD,
    VC,
)


@jit_internal
def load(buf, p, s, i, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres, widths, dt):
    """Fill the record at p (row stride s) with agent i's state, command, Ψ̂, parameters
    (copied, or derived once: k_v/η_v, 1/(2a²), 2a², e^(−b dt), the kind's switches),
    accumulators, RBF weights, centres and gains, and its run's wind (rows D0)."""
    for c in range(NSTATE):
        buf[p + c * s] = S[c, i]
    for c in range(3):
        buf[p + (VC + c) * s] = CMD[c, i]
    buf[p + PH * s] = PH_[i]
    buf[p + KEY * s] = f64_from_bits(IP[L.KEY, i])
    for c in range(len(COPIED)):
        row, src = COPIED[c]
        buf[p + row * s] = P[src, i]
    buf[p + KVE * s] = P[L.K_V, i] / P[L.ETA_NOM, i]
    buf[p + IA2 * s] = 1.0 / (2.0 * P[L.GAIN_A, i] * P[L.GAIN_A, i])
    buf[p + A2 * s] = 2.0 * P[L.GAIN_A, i] * P[L.GAIN_A, i]
    buf[p + DECAY * s] = exp(-P[L.GAIN_B, i] * dt)
    kind = IP[L.KIND, i]
    buf[p + PPC * s] = PPC_ON[kind]
    buf[p + AG * s] = ACTOR_GAIN[kind]
    r = IP[L.RUN, i]
    for c in range(len(COPIED_RUN)):
        row, src = COPIED_RUN[c]
        buf[p + row * s] = RP[src, r]
    for c in range(3):
        # the wind without faults (constant; the fault pre-step overwrites D0 … D1)
        buf[p + (D0 + c) * s] = RP[L.WIND + c, r] + GUST[c, r]
        # rows the fault pre-step writes, defined for the padding lanes
        buf[p + (MEAS + c) * s] = S[c, i]
        buf[p + (TRUE_LEAD + c) * s] = 0.0
    for c in range(L.NACC):
        buf[p + (ACC + c) * s] = ACC_[c, i]
    # no separation barrier until the filter's pre-pass sets one (`tile._barriers`)
    buf[p + SB1 * s] = -math.inf
    buf[p + SB2 * s] = -math.inf
    for c in range(3):
        buf[p + (SN1 + c) * s] = 0.0
        buf[p + (SN2 + c) * s] = 0.0
    for j in range(CA.shape[0]):
        q = p + (NODES + NB * j) * s
        for c in range(3):
            buf[q + (N_ACTOR + c) * s] = CA[j, c, i]
            buf[q + (N_CRITIC + c) * s] = CC[j, c, i]
            buf[q + (N_CENTRE + c) * s] = centres[j, c]
        buf[q + N_GAIN * s] = node_gain(widths[j])


@jit_internal
def store(buf, p, s, i, S, CA, CC, PH_, CMD, ACC_):
    """Write what the step changes in the record at p back into agent i's columns."""
    for c in range(NSTATE):
        S[c, i] = buf[p + c * s]
    for c in range(3):
        CMD[c, i] = buf[p + (VC + c) * s]
    PH_[i] = buf[p + PH * s]
    for c in range(L.NACC):
        ACC_[c, i] = buf[p + (ACC + c) * s]
    for j in range(CA.shape[0]):
        q = p + (NODES + NB * j) * s
        for c in range(3):
            CA[j, c, i] = buf[q + (N_ACTOR + c) * s]
            CC[j, c, i] = buf[q + (N_CRITIC + c) * s]
