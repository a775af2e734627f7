"""Resolve a validated Scenario into per-follower numbers (seeded draws included).

Everything random about a run (drawn initial errors, Δη, disturbance phases, noise keys)
comes from ``numpy.random.default_rng(sim.seed)`` here or from counter-based keys derived
from it, so a seed fixes the run bit for bit.
"""

import math
from dataclasses import replace

import numpy as np

from ppcrl.core.rbf import diagonal_centres
from ppcrl.engine.resolved import Resolved  # its own module: light to import
from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Pattern, Scenario

AXES = "xyz"


def leader_frame_to_world(offsets: np.ndarray, course: float, pitch: float) -> np.ndarray:
    """(M, 3) slots (forward, right, up; m) turned into north/east/up by the leader's
    course and pitch (rad): forward (cθ cψ, cθ sψ, sθ), right (−sψ, cψ, 0), up
    (−sθ cψ, −sθ sψ, cθ); the engine's `step.slot` at a pitch of 0 bit for bit."""
    f, r, u = offsets[:, 0], offsets[:, 1], offsets[:, 2]
    c, s = math.cos(course), math.sin(course)
    ct, st = math.cos(pitch), math.sin(pitch)
    fh = f * ct - u * st if pitch != 0.0 else f
    up = f * st + u * ct if pitch != 0.0 else u
    return np.column_stack([fh * c - r * s, fh * s + r * c, up])


#: the separation filter's pairwise pre-pass is O(n²) per run: formations up to this size
FILTER_MAX_FOLLOWERS = 256


def _check_separation(
    sc: Scenario, lead: np.ndarray, pos: np.ndarray, slots: np.ndarray, listed: bool
) -> None:
    """ScenarioError naming the pair when the steady funnels of two slots (or a slot and
    the leader) let the UAVs come closer than `safety.min_separation_m` (|δ_i − δ_j| −
    √3 (μ∞_i + μ∞_j) < d, the funnel boxes' corners), and, with the separation filter on,
    when two UAVs start closer than d (the filter keeps a distance, it cannot restore one)
    or the filter cannot run (the literal law, a formation over FILTER_MAX_FOLLOWERS)."""
    saf = sc.safety
    d = saf.min_separation_m
    m = pos.shape[0]
    if saf.filter:
        if sc.controller.kind == "literal":
            raise ScenarioError("safety.filter", "the literal law (22) has no filter seam")
        if m > FILTER_MAX_FOLLOWERS:
            raise ScenarioError(
                "safety.filter",
                f"runs formations of at most {FILTER_MAX_FOLLOWERS} followers ({m} here)",
            )
    if d <= 0 or m == 0:
        return
    # the leader (index 0: its slot is 0, no funnel) and the followers' slots, closer than
    # d once the steady funnels' corners are taken off
    steady = np.full(m + 1, math.sqrt(3.0) * sc.funnel.mu_inf)
    steady[0] = 0.0
    found = _closest(np.vstack([np.zeros((1, 3)), slots]), steady, d)
    if found is not None:
        i, j, gap, room = found
        raise ScenarioError(
            _field(j - 1, listed),
            f"{_who(i)} and {_who(j)} have slots {gap:.2f} m apart: their steady funnels "
            f"(μ∞ = {sc.funnel.mu_inf:g} m per axis) let them come within "
            f"{max(room, 0.0):.2f} m, below safety.min_separation_m = {d:g} m",
        )
    if not saf.filter:
        return
    found = _closest(np.vstack([lead[None, :], pos]), np.zeros(m + 1), d)
    if found is not None:
        i, j, gap, _ = found
        raise ScenarioError(
            _field(j - 1, listed),
            f"{_who(i)} and {_who(j)} start {gap:.2f} m apart, below "
            f"safety.min_separation_m = {d:g} m: the separation filter keeps a distance, "
            "it cannot restore one",
        )


#: formations of up to this many points are checked pair by pair (no k-d tree to import)
BRUTE_MAX = 256


def _closest(
    points: np.ndarray, reach: np.ndarray, d: float
) -> tuple[int, int, float, float] | None:
    """The pair i < j of points (n, 3) with the least room |p_i − p_j| − reach_i − reach_j
    when that is below d, as (i, j, distance, room); else None. Up to BRUTE_MAX points
    every pair is tried; above, a k-d tree finds the candidates (O(n log n))."""
    n = points.shape[0]
    if n <= BRUTE_MAX:
        close = np.column_stack(np.triu_indices(n, 1))
    else:
        from scipy.spatial import cKDTree

        close = cKDTree(points).query_pairs(d + 2.0 * float(reach.max()), output_type="ndarray")
        close = close[np.lexsort((close[:, 1], close[:, 0]))]  # ties: the first pair, as above
    if not close.size:
        return None
    gap = np.linalg.norm(points[close[:, 0]] - points[close[:, 1]], axis=-1)
    room = gap - reach[close[:, 0]] - reach[close[:, 1]]
    k = int(np.argmin(room))
    if room[k] >= d:
        return None
    i, j = sorted(int(v) for v in close[k])
    return i, j, float(gap[k]), float(room[k])


def _who(k: int) -> str:
    """Index k of [leader, followers…] as in messages: the leader, UAV 1, …"""
    return "the leader" if k == 0 else f"UAV {k}"


def _field(i: int, listed: bool) -> str:
    """The field naming follower i (0-based)."""
    return f"followers.uavs.{i}" if listed else f"followers (UAV {i + 1})"


def _weights(value: float | list[float], nodes: int) -> np.ndarray:
    return np.full(nodes, float(value)) if isinstance(value, float | int) else np.array(value)


def pattern_offsets(pattern: Pattern, course_rad: float) -> np.ndarray:
    """Offsets (count, 3) behind the leader's initial heading: line, vee or grid."""
    n, s = pattern.count, pattern.spacing
    idx = np.arange(n)
    back: np.ndarray
    side: np.ndarray
    if pattern.kind == "line":
        back, side = (idx + 1) * s, np.zeros(n)
    elif pattern.kind == "vee":
        rank = idx // 2 + 1
        back, side = rank * s, np.where(idx % 2 == 0, 1.0, -1.0) * rank * s
    else:
        cols = math.ceil(math.sqrt(n))
        back = (idx // cols + 1) * s
        side = (idx % cols - (cols - 1) / 2.0) * s
    c, si = math.cos(course_rad), math.sin(course_rad)
    # body (forward, right) -> (north, east): forward = −back
    north = -back * c - side * si
    east = -back * si + side * c
    return np.column_stack([north, east, np.zeros(n)])


def _disturbance(sc: Scenario, m: int, rng: np.random.Generator) -> np.ndarray:
    d = sc.disturbance
    out = np.zeros((m, 30))
    amp = np.array(d.amplitude)
    if d.kind == "constant":
        out[:, 0:3] = amp
    elif d.kind == "sinusoidal":
        a = np.zeros((m, 3, 3))
        a[:, :, 0] = amp
        f = np.full((m, 3, 3), d.frequency_hz)
        ph = np.zeros((m, 3, 3))
        ph[:, :, 0] = np.array([0.0, 0.5 * math.pi, 0.25 * math.pi])
        out[:, 3:12], out[:, 12:21], out[:, 21:30] = (x.reshape(m, 9) for x in (a, f, ph))
    elif d.kind == "random":
        lo, hi = d.frequency_range_hz
        a = np.broadcast_to(amp[None, :, None] / 3.0, (m, 3, 3))
        f = rng.uniform(min(lo, hi), max(lo, hi), size=(m, 3, 3))
        ph = rng.uniform(0.0, 2.0 * math.pi, size=(m, 3, 3))
        out[:, 3:12], out[:, 12:21], out[:, 21:30] = (x.reshape(m, 9) for x in (a, f, ph))
    return out


def resolve(sc: Scenario, kind: str | None = None) -> Resolved:
    """Resolve followers, initial conditions, funnel sizes and draws; check the funnel.

    Computed once per scenario (scenarios are immutable) and kept on it; `kind` overrides
    the scenario's controller variant. Raises ScenarioError naming the UAV, axis, error
    and bound when an initial error does not lie strictly inside its funnel
    (|ω_k(0)| < ζ_k(0)).
    """
    kind = kind or sc.controller.kind
    if kind == "mpc":
        _check_mpc(sc)
    cache = sc._resolved
    if kind not in cache:
        base = cache.get(sc.controller.kind) or _resolve(sc)
        cache[sc.controller.kind] = base
        cache[kind] = base if kind == base.kind else replace(base, kind=kind)
    return cache[kind]


def _check_mpc(sc: Scenario) -> None:
    """ScenarioError for what the kind mpc (`ppcrl.optimal.mpc`) does not fly."""
    every = sc.controller.mpc.interval_s / sc.sim.dt
    if abs(every - round(every)) > 1e-9 * every or round(every) < 1:
        raise ScenarioError(
            "controller.mpc.interval_s",
            f"must be a whole number of sim.dt = {sc.sim.dt:g} s "
            f"({sc.controller.mpc.interval_s:g} s here)",
        )
    if sc.safety.filter:
        raise ScenarioError("safety.filter", "the kind mpc has no filter seam")
    if sc.formation.frame == "leader":
        raise ScenarioError("formation.frame", "the kind mpc flies world-frame slots")
    if sc.plant.kind != "first-order":
        raise ScenarioError("plant.kind", "the kind mpc runs on the first-order plant")


def _resolve(sc: Scenario) -> Resolved:
    from ppcrl.engine import graph, limits, navigation, path

    segs = tuple(path.segments(sc.leader, sc.sim.duration))  # or one line naming the field
    rng = np.random.default_rng(sc.sim.seed)
    lead = sc.leader
    lpos = np.array(lead.position, dtype=float)
    course = math.radians(lead.course_deg)
    nodes = sc.controller.rbf.nodes
    fl = sc.followers
    frame_leader = sc.formation.frame == "leader"
    if fl.pattern is not None:
        # in the leader frame the slots are the pattern itself (forward, right, up)
        offsets = pattern_offsets(fl.pattern, 0.0 if frame_leader else course)
        m = fl.pattern.count
        crit = np.tile(_weights(fl.pattern.critic_w0, nodes), (m, 1))
        act = np.tile(_weights(fl.pattern.actor_w0, nodes), (m, 1))
        listed_pos: list = [None] * m
        listed_err: list = [None] * m
        speeds = np.full(m, lead.speed)
        courses = np.full(m, course)
        pitches = np.full(m, math.radians(lead.pitch_deg))
        deta_listed: list = [None] * m
    else:
        uavs = fl.uavs or []
        m = len(uavs)
        offsets = np.array([u.offset for u in uavs], dtype=float)
        crit = np.array([_weights(u.critic_w0, nodes) for u in uavs])
        act = np.array([_weights(u.actor_w0, nodes) for u in uavs])
        listed_pos = [u.position for u in uavs]
        listed_err = [u.initial_error for u in uavs]
        speeds = np.array([u.speed or lead.speed for u in uavs], dtype=float)
        courses = np.array(
            [
                math.radians(u.course_deg if u.course_deg is not None else lead.course_deg)
                for u in uavs
            ]
        )
        pitches = np.array(
            [math.radians(u.pitch_deg if u.pitch_deg is not None else lead.pitch_deg) for u in uavs]
        )
        deta_listed = [u.delta_eta for u in uavs]
    mu0_cfg = sc.funnel.mu0
    mu0 = np.tile(
        np.array([mu0_cfg] * 3 if isinstance(mu0_cfg, float | int) else mu0_cfg, dtype=float),
        (m, 1),
    )
    # where the slots are at t = 0, north/east/up
    frame_pitch = frame_leader and sc.formation.pitch
    slots0 = (
        leader_frame_to_world(offsets, course, math.radians(lead.pitch_deg) if frame_pitch else 0.0)
        if frame_leader
        else offsets
    )
    # initial errors: listed position / listed error / drawn / zero
    frac = fl.initial_error_fraction
    drawn = rng.uniform(-1.0, 1.0, size=(m, 3))
    err0 = np.zeros((m, 3))
    for i in range(m):
        if listed_pos[i] is not None:
            err0[i] = np.array(listed_pos[i]) - lpos - slots0[i]
        elif listed_err[i] is not None:
            err0[i] = listed_err[i]
        elif frac is not None:
            err0[i] = drawn[i] * frac * mu0[i]
    neighbours = sc.communication.information == "neighbours"
    if neighbours:
        pairs, windows = graph.compile_graph(sc.communication, m)
    else:
        pairs, windows = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 2))
    # the error the funnel takes: the true one, or the consensus error with neighbours
    seen0 = graph.consensus_error(err0, pairs, windows) if neighbours else err0
    if sc.funnel.size_from_initial:
        mu0 = np.maximum(mu0, sc.funnel.initial_margin * np.abs(seen0))
    bad = np.argwhere(np.abs(seen0) >= mu0)
    if bad.size:
        i, k = (int(v) for v in bad[0])
        where = f"followers.uavs.{i}" if fl.uavs is not None else f"followers (UAV {i})"
        what = "consensus error" if neighbours else "initial error"
        raise ScenarioError(
            where,
            f"UAV {i + 1} starts outside its funnel on {AXES[k]}: {what} "
            f"{seen0[i, k]:.2f} m, bound |ω(0)| < ζ(0) = {mu0[i, k]:.2f} m "
            f"({len(bad)} axis/UAV pairs in all); set funnel.size_from_initial = true "
            "to size the funnel from the initial errors",
        )
    # the funnel's rate: checked against what the limits allow, or picked ("auto")
    rho = limits.check(sc, seen0, mu0, course)
    # and against what navigation allows
    fastest = max([lead.speed, *(seg[1] for seg in segs)])
    navigation.check(sc, mu0, rho, fastest, round(sc.sim.duration / sc.sim.dt))
    init = np.column_stack([lpos + slots0 + err0, speeds, courses, pitches])
    _check_separation(sc, lpos, init[:, :3], slots0, fl.uavs is not None)
    # Δη: listed, else drawn uniformly within ±range
    rngs = np.array(sc.autopilot.delta_eta_range)
    deta = rng.uniform(-1.0, 1.0, size=(m, 3)) * rngs
    for i, d in enumerate(deta_listed):
        if d is not None:
            deta[i] = d
    eta = np.array(sc.autopilot.eta)
    if np.any(eta + deta <= 0):
        raise ScenarioError("followers.delta_eta", "eta + delta_eta must stay > 0")
    rbf = sc.controller.rbf
    centres = (
        np.array(rbf.centres, dtype=float)
        if rbf.centres is not None
        else diagonal_centres(nodes, rbf.spacing)
    )
    widths = (
        np.full(nodes, float(rbf.width))
        if isinstance(rbf.width, float | int)
        else np.array(rbf.width, dtype=float)
    )
    dist = _disturbance(sc, m, rng)
    lost = np.full(m, math.inf)
    for loss in sc.faults.loss:
        lost[loss.uav - 1] = min(lost[loss.uav - 1], loss.time_s)  # UAV numbers from 1
    keys = rng.integers(0, 2**62, size=m, dtype=np.int64)
    run_key = int(rng.integers(0, 2**62))
    nav0 = navigation.start_errors(sc, m, rng)  # last: no earlier draw moves
    sim = sc.sim
    steps = round(sim.duration / sim.dt)
    arrays = (offsets, init, mu0, crit, act, deta, dist, centres, widths, lost, keys, nav0)
    for a in arrays:
        a.setflags(write=False)
    return Resolved(
        scenario=sc,
        kind=sc.controller.kind,
        dt=sim.dt,
        steps=steps,
        steady_from=math.ceil((1.0 - sim.steady_fraction) * steps),
        separation_every=sim.separation_every,
        offsets=offsets,
        init=init,
        mu0=mu0,
        critic0=crit,
        actor0=act,
        delta_eta=deta,
        dist=dist,
        centres=centres,
        widths=widths,
        lost_at=lost,
        keys=keys,
        run_key=run_key,
        frame_leader=frame_leader,
        frame_pitch=frame_pitch,
        rho=rho,
        segments=segs,
        neighbours=neighbours,
        edges=_frozen(pairs),
        edge_windows=_frozen(windows),
        nav_error0=nav0,
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
