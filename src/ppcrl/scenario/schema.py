"""The scenario schema: every field, its unit, default and rule, declared once.

Unknown keys are rejected everywhere (``extra="forbid"``). Types are strict: a number is
never read from a string or a boolean, an integer never from a float. Every number is
finite unless its field says otherwise (the actuator limits, whose default ∞ means "no
limit"); every integer fits the engine's 64-bit integers; every text is one printable line.
Angles in files are in degrees; the engine converts to radians. Position frame: x north,
y east, z up (m).
"""

import math
from typing import Annotated, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    model_validator,
)

from ppcrl.core.kinds import KIND_HELP, ControllerKind

#: the largest coordinate or vector component a scenario may hold (m, m/s): far beyond any
#: flight, small enough that sums and squares of a state stay finite
BIG = 1e7
#: the largest integer count or period (steps) the engine takes
INT_MAX = 2**31 - 1

Num = Annotated[float, Field(ge=-BIG, le=BIG)]
Vec3 = Annotated[list[Num], Field(min_length=3, max_length=3)]
NonNegVec3 = Annotated[
    list[Annotated[float, Field(ge=0, le=BIG)]], Field(min_length=3, max_length=3)
]
PosVec3 = Annotated[list[Annotated[float, Field(gt=0, le=BIG)]], Field(min_length=3, max_length=3)]
Prob = Annotated[float, Field(ge=0, lt=1)]
Angle = Annotated[float, Field(ge=-360, le=360, description="deg")]
Pitch = Annotated[float, Field(ge=-90, le=90, description="deg")]
#: a limit that may be infinite ("none"); NaN is rejected by the bound
Limit = Annotated[float, Field(gt=0, allow_inf_nan=True)]
Inf = float("inf")


def _one_line(text: str) -> str:
    bad = next((c for c in text if not c.isprintable() or c == "\\"), None)
    if bad is not None:
        raise ValueError(f"must be one line of printable text without backslashes (found {bad!a})")
    return text


Text = Annotated[str, Field(max_length=200), AfterValidator(_one_line)]


class Strict(BaseModel):
    # frozen: a validated scenario never changes, so what is derived from it (its resolved
    # numbers, `ppcrl.engine.setup.resolve`) is computed once
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class Sim(Strict):
    dt: float = Field(0.01, gt=0, le=0.1, description="integration and control step (s)")
    duration: float = Field(60.0, gt=0, le=36000, description="horizon (s)")
    seed: int = Field(0, ge=0, lt=2**63, description="seed of every random draw")
    log_every: int = Field(
        1, ge=0, le=INT_MAX, description="log every n-th step (0: no time series)"
    )
    separation_every: int = Field(
        1, ge=1, le=INT_MAX, description="steps between separation checks"
    )
    steady_fraction: float = Field(0.2, gt=0, le=1, description="final share for steady_rmse")

    @model_validator(mode="after")
    def _steps(self) -> "Sim":
        if self.duration / self.dt > 5e7:
            raise ValueError("duration/dt must not exceed 5e7 steps")
        if round(self.duration / self.dt) < 1:
            raise ValueError("duration must last at least one step (dt)")
        return self


class Segment(Strict):
    start: float = Field(ge=0, le=36000, description="segment start time (s)")
    speed: float = Field(gt=0, le=BIG, description="target speed (m/s)")
    course_rate_deg_s: float = Field(0.0, ge=-30, le=30, description="course rate (deg/s)")
    pitch_deg: float = Field(0.0, ge=-30, le=30, description="target pitch (deg)")


class Waypoint(Strict):
    position: Annotated[list[Num], Field(min_length=2, max_length=2)] = Field(
        description="north, east (m); the path is flown level at the leader's altitude"
    )
    speed: float = Field(gt=0, le=BIG, description="speed on the leg to this waypoint (m/s)")
    turn_radius_m: float = Field(
        50.0, gt=0, le=BIG, description="radius of the fly-by turn at this waypoint (m)"
    )


class Loiter(Strict):
    radius_m: float = Field(gt=0, le=BIG, description="circle flown after the last waypoint")
    direction: Literal["right", "left"] = Field("right", description="turn direction")


class Leader(Strict):
    position: Vec3 = Field(
        [30.0, 0.0, 500.0], description="initial position (m; x north, y east, z up)"
    )
    speed: float = Field(8.0, gt=0, le=BIG, description="initial speed (m/s)")
    course_deg: Angle = Field(0.0, description="initial course (deg, clockwise from north)")
    pitch_deg: float = Field(0.0, ge=-30, le=30, description="initial pitch (deg, nose up)")
    speed_rate: float = Field(0.5, gt=0, description="speed-hold rate towards targets (1/s)")
    pitch_rate: float = Field(1.0, gt=0, description="pitch-hold rate towards targets (1/s)")
    segments: list[Segment] = Field(
        default_factory=list, description="legs of the path, each from its start time on"
    )
    course_accel_deg_s2: Limit = Field(
        Inf,
        description="the course rate ramps to each segment's at most this fast (deg/s²; "
        "inf: a step at each start, as stated)",
    )
    pitch_slew_deg_s: Limit = Field(
        Inf,
        description="the target pitch moves to each segment's at most this fast (deg/s; "
        "inf: a step at each start, as stated)",
    )
    waypoints: list[Waypoint] = Field(
        default_factory=list,
        description="a mission instead of segments: legs to each waypoint, fly-by turns",
    )
    loiter: Loiter | None = Field(None, description="after the last waypoint, circle")
    bank_max_deg: float = Field(
        35.0, gt=0, lt=90, description="the steepest bank a turn may need (deg)"
    )

    @model_validator(mode="after")
    def _ordered(self) -> "Leader":
        starts = [s.start for s in self.segments]
        if starts != sorted(starts):
            raise ValueError("segments must be ordered by start time")
        if self.waypoints and self.segments:
            raise ValueError("give segments or waypoints, not both")
        if self.loiter is not None and not self.waypoints:
            raise ValueError("loiter follows the last waypoint: give waypoints")
        return self


class Autopilot(Strict):
    eta: PosVec3 = Field(
        [1.0, 10.0, 10.0],
        description="autopilot rates η of (2) for speed, course, pitch (1/s)",
    )
    delta_eta_range: NonNegVec3 = Field(
        [0.0, 0.0, 0.0], description="model uncertainty: Δη drawn per UAV in ±this (1/s)"
    )

    @model_validator(mode="after")
    def _positive(self) -> "Autopilot":
        for k, (e, d) in enumerate(zip(self.eta, self.delta_eta_range, strict=True)):
            if d >= e:
                raise ValueError(f"delta_eta_range[{k}] must be smaller than eta[{k}]")
        return self


def _below_90(v: float) -> float:
    if math.isfinite(v) and v >= 90:
        raise ValueError("must be below 90 (or inf: no limit)")
    return v


def _rate_or_auto(v: object) -> object:
    if isinstance(v, str) and v != "auto":
        raise ValueError("must be a number ≥ 0 (1/s) or 'auto'")
    return v


class Funnel(Strict):
    mu0: Num | Vec3 = Field(4.0, description="initial bound μ₀ (m), scalar or per axis")
    mu_inf: float = Field(0.2, gt=0, description="steady bound μ∞ (m)")
    rho: Annotated[
        Annotated[float, Field(ge=0, le=BIG)] | Literal["auto"], BeforeValidator(_rate_or_auto)
    ] = Field(
        0.5,
        description="decay rate ρ (1/s), or 'auto': the fastest the limits allow from the "
        "initial errors (docs/limits.md)",
    )
    check_feasibility: bool = Field(
        True,
        description="refuse a run whose funnel the plant's limits cannot meet from its "
        "initial errors (docs/limits.md); false runs it anyway",
    )
    size_from_initial: bool = Field(False, description="μ₀ per UAV/axis ≥ margin·|ω(0)|")
    initial_margin: float = Field(
        1.25, gt=1, description="margin of size_from_initial: μ₀ ≥ margin·|ω(0)|"
    )

    @model_validator(mode="after")
    def _order(self) -> "Funnel":
        mu0 = [self.mu0] * 3 if isinstance(self.mu0, float | int) else self.mu0
        if min(mu0) < self.mu_inf:
            raise ValueError("mu0 must be at least mu_inf on every axis")
        return self


class Rbf(Strict):
    nodes: int = Field(7, ge=1, le=64, description="RBF nodes L")
    spacing: float = Field(1.0, gt=0, description="diagonal centres (j − (L+1)/2)·spacing")
    centres: list[Vec3] | None = Field(None, description="explicit centres, one per node")
    width: Num | list[Annotated[float, Field(gt=0, le=BIG)]] = Field(2.0, description="b_j")

    @model_validator(mode="after")
    def _shapes(self) -> "Rbf":
        if self.centres is not None and len(self.centres) != self.nodes:
            raise ValueError(f"centres must list {self.nodes} points (one per node)")
        if isinstance(self.width, list) and len(self.width) != self.nodes:
            raise ValueError(f"width must be a number or {self.nodes} numbers")
        if isinstance(self.width, float | int) and self.width <= 0:
            raise ValueError("width must be > 0")
        return self


class Mpc(Strict):
    horizon_s: float = Field(
        2.0, gt=0, le=60, description="prediction horizon of the kind mpc (s; whole intervals)"
    )
    interval_s: float = Field(
        0.1,
        gt=0,
        le=10,
        description="the kind mpc re-solves every interval and holds the command over it "
        "(s; a whole number of sim.dt)",
    )
    substeps: int = Field(
        2,
        ge=0,
        le=1000,
        description="RK4 steps per interval in the prediction, the cost sampled at each "
        "(0: one per sim.dt, the engine's own discretization)",
    )
    funnel_constraint: bool = Field(
        True, description="the funnel |ω| < ζ as a constraint at the prediction's nodes"
    )
    disturbance_gain: float = Field(
        0.7,
        ge=0,
        le=1,
        description="offset-free MPC: each interval the velocity-disturbance estimate d̂ "
        "moves by this share of the last prediction's position miss / interval (0: none)",
    )
    disturbance_rate_gain: float = Field(
        0.3,
        ge=0,
        le=1,
        description="and its rate ḋ̂ (the prediction uses d̂ + ḋ̂ τ) by this share of the "
        "miss / interval² (0: a constant disturbance)",
    )
    max_iter: int = Field(100, ge=1, le=10000, description="IPOPT's iteration limit per solve")
    tol: float = Field(1e-6, gt=0, le=1, description="IPOPT's tolerance")

    @model_validator(mode="after")
    def _blocks(self) -> "Mpc":
        blocks = self.horizon_s / self.interval_s
        if round(blocks) < 1 or abs(blocks - round(blocks)) > 1e-9 * blocks:
            raise ValueError("horizon_s must be a whole number (≥ 1) of interval_s")
        if round(blocks) > 200:
            raise ValueError("horizon_s must be at most 200 intervals")
        return self


class Controller(Strict):
    kind: ControllerKind = Field("ppc-rl", description=KIND_HELP)
    c: float = Field(0.4, gt=0, description="feedback gain c of (15); see docs/design.md")
    a: float = Field(2.0, gt=0, description="constant a of the adaptive law (28)")
    b: float = Field(0.5, ge=0, description="decay b of (28): dΨ̂/dt = −bΨ̂ + … (1/s)")
    k_c: float = Field(0.8, gt=0, description="critic learning gain k_c of (21)")
    k_a: float = Field(1.0, gt=0, description="actor learning gain k_a of (23)")
    k_v: float = Field(5.0, gt=0, description="speed overdrive of v*")
    psi_hat0: float = Field(0.0, ge=0, description="initial Ψ̂ of (28)")
    allow_gain_violation: bool = Field(False, description="run gains that break (24)")
    limits: Literal["aware", "ignore"] = Field(
        "aware",
        description="'aware': commands stay within what plant.* and actuators.* rate limits "
        "let the nominal autopilot realise (docs/limits.md); 'ignore': as without limits",
    )
    brake_fraction: float = Field(
        0.5,
        gt=0,
        le=1,
        description="share of the limited acceleration the limits-aware law plans to brake "
        "with (docs/limits.md)",
    )
    rbf: Rbf = Field(default_factory=Rbf, description="the RBF network of critic and actor")
    mpc: Mpc = Field(
        default_factory=Mpc,
        description="the receding-horizon NMPC of the kind mpc (docs/optimality.md)",
    )

    @model_validator(mode="after")
    def _gain_condition(self) -> "Controller":
        ok = self.k_a > 0.5 and self.k_a > self.k_c > self.k_a / 2
        if not ok and not self.allow_gain_violation:
            raise ValueError(
                f"gain condition (24) k_a > 1/2 and k_a > k_c > k_a/2 fails for "
                f"k_c={self.k_c:g}, k_a={self.k_a:g}; set controller.allow_gain_violation "
                "= true to run it anyway"
            )
        return self


class Plant(Strict):
    kind: Literal["first-order", "jsbsim"] = Field(
        "first-order",
        description="'first-order': the model (1)–(2) the controller is designed on (the "
        "paper's); 'jsbsim': a 6-DOF aircraft per follower in JSBSim under an inner-loop "
        "autopilot (docs/plants.md)",
    )
    aircraft: Text = Field(
        "aerosonde",
        description="with kind = 'jsbsim': the JSBSim aircraft, the package's Aerosonde "
        "(Beard & McLain 2012) or any aircraft of the jsbsim wheel by name (J3Cub, c172p …)",
    )
    aircraft_root: Text | None = Field(
        None,
        description="a folder holding aircraft/NAME/NAME.xml, for an aircraft of your own "
        "(default: the package's, then the wheel's)",
    )
    accel_max: Limit = Field(
        Inf, description="|dv/dt| the aircraft can reach (m/s²; inf: none, the paper's)"
    )
    bank_max_deg: Annotated[Limit, AfterValidator(_below_90)] = Field(
        Inf,
        description="steepest bank: the turn rate |dψ/dt| stays ≤ g tan(bank)/v (deg, "
        "below 90; inf: none, the paper's)",
    )
    pitch_rate_max_deg_s: Limit = Field(
        Inf, description="|dθ/dt| the aircraft can reach (deg/s; inf: none, the paper's)"
    )


class Envelope(Strict):
    speed_min: float = Field(3.0, gt=0, description="m/s")
    speed_max: float = Field(60.0, gt=0, description="m/s")
    pitch_max_deg: float = Field(20.0, gt=0, le=60, description="|θ*| limit (deg)")
    along_min: float = Field(0.6, gt=0, le=1, description="× v_r, commanded along-track")
    along_max: float = Field(1.5, ge=1, description="× v_r")
    cross: float = Field(0.5, gt=0, description="cross-track correction limit (× v_r)")
    vertical: float = Field(0.5, gt=0, description="vertical correction limit (× v_r)")

    @model_validator(mode="after")
    def _order(self) -> "Envelope":
        if self.speed_min >= self.speed_max:
            raise ValueError("speed_min must be below speed_max")
        return self


class Disturbance(Strict):
    kind: Literal["none", "constant", "sinusoidal", "random"] = Field(
        "none", description="the additive disturbance l(t) of (1) on v, ψ, θ"
    )
    amplitude: NonNegVec3 = Field([0.0, 0.0, 0.0], description="its size per channel")
    frequency_hz: float = Field(0.1, gt=0, description="sinusoidal frequency")
    frequency_range_hz: Annotated[
        list[Annotated[float, Field(gt=0)]], Field(min_length=2, max_length=2)
    ] = Field([0.02, 0.5], description="random: frequencies drawn in [low, high] (Hz)")


class Wind(Strict):
    constant: Vec3 = Field(
        [0.0, 0.0, 0.0],
        description="steady wind velocity (m/s; x north, y east, z up): the air moves this way",
    )
    gust_amplitude: NonNegVec3 = Field([0.0, 0.0, 0.0], description="sinusoidal gust (m/s)")
    gust_frequency_hz: float = Field(0.2, gt=0, description="gust frequency (Hz)")
    turbulence_sigma: NonNegVec3 = Field(
        [0.0, 0.0, 0.0], description="turbulence standard deviation per axis (m/s)"
    )
    turbulence_tau_s: float = Field(2.0, gt=0, description="first-order (Dryden-style) filter")


class Sensors(Strict):
    noise_sigma_m: float = Field(0.0, ge=0, description="white position noise, σ (m)")
    bias_m: Vec3 = Field([0.0, 0.0, 0.0], description="constant position bias (m; x, y, z)")
    drift_sigma_m: float = Field(0.0, ge=0, description="random-walk drift, steady σ (m)")
    drift_tau_s: float = Field(60.0, gt=0, description="drift correlation time (s)")
    delay_s: float = Field(0.0, ge=0, le=10, description="measurement delay (s)")
    gnss_rate_hz: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="position fixes per second (Hz; a whole number of steps apart); "
        "none: a fix every step. Between fixes the controller has the estimator's "
        "prediction (navigation.estimator = 'kalman') or the last fix held",
    )


class Navigation(Strict):
    estimator: Literal["none", "kalman"] = Field(
        "none",
        description="what the controller's position is: 'none' the sensor's measurement "
        "(the paper's), 'kalman' a per-UAV Kalman filter on position, velocity "
        "disturbance and the sensor's drift, fed by the fixes and predicted by the UAV's "
        "own air velocity (docs/navigation.md)",
    )
    wind_walk: float = Field(
        0.5,
        gt=0,
        le=1000,
        description="the filter's model of the velocity disturbance (wind + l(t)): a "
        "random walk of this intensity (m/s per √s)",
    )
    wind_prior: float = Field(
        2.0,
        ge=0,
        le=BIG,
        description="the filter's initial σ of the velocity disturbance (m/s)",
    )
    start: Literal["converged", "first-fix"] = Field(
        "converged",
        description="how the filter starts: 'converged' as after running before the "
        "formation engages (its steady covariance, an error drawn from it), 'first-fix' "
        "cold at the first fix (docs/navigation.md measures both)",
    )
    check: bool = Field(
        True,
        description="refuse a run whose funnel ζ(t) is narrower than the navigation "
        "error allows (6 σ of the position the controller is given + |bias|, and delay and "
        "held fixes without the filter: docs/navigation.md); false runs it anyway",
    )


class Link(Strict):
    delay_s: float = Field(0.0, ge=0, le=10, description="leader-state delay")
    loss_probability: Prob = Field(0.0, description="chance a leader packet is lost")
    extrapolate: bool = Field(False, description="dead-reckon a held packet")


class Actuators(Strict):
    speed_min: float = Field(0.0, ge=0, le=BIG, description="least commanded speed (m/s)")
    speed_max: Limit = Field(Inf, description="largest commanded speed (m/s; inf: none)")
    pitch_max_deg: float = Field(90.0, gt=0, le=90, description="|θ*| limit (deg)")
    speed_rate: Limit = Field(Inf, description="|dv*/dt| limit (m/s²)")
    course_rate_deg_s: Limit = Field(Inf, description="|dψ*/dt| limit (deg/s; inf: none)")
    pitch_rate_deg_s: Limit = Field(Inf, description="|dθ*/dt| limit (deg/s; inf: none)")


class Loss(Strict):
    uav: int = Field(
        ge=1, le=INT_MAX, description="the follower lost: its number, 1 for 'UAV 1' as in figures"
    )
    time_s: float = Field(ge=0, le=36000, description="when it is lost (s)")


class Faults(Strict):
    loss: list[Loss] = Field(default_factory=list, description="followers lost mid-run")


class Follower(Strict):
    offset: Vec3 = Field(
        description="slot relative to the leader (m; x north, y east, z up, fixed in the earth "
        "frame)"
    )
    position: Vec3 | None = Field(None, description="absolute initial position (m)")
    initial_error: Vec3 | None = Field(None, description="ω(0) (m)")
    speed: float | None = Field(None, gt=0, le=BIG, description="default: the leader's")
    course_deg: Angle | None = Field(None, description="initial course (deg; the leader's)")
    pitch_deg: Pitch | None = Field(None, description="initial pitch (deg; the leader's)")
    critic_w0: Num | list[Num] = Field(0.7, description="initial critic weights (one or L)")
    actor_w0: Num | list[Num] = Field(0.6, description="initial actor weights (one or L)")
    delta_eta: Vec3 | None = Field(None, description="this UAV's Δη (1/s; default: drawn)")

    @model_validator(mode="after")
    def _one_start(self) -> "Follower":
        if self.position is not None and self.initial_error is not None:
            raise ValueError("give position or initial_error, not both")
        return self


class Pattern(Strict):
    kind: Literal["line", "vee", "grid"] = Field(description="line, vee or grid")
    count: int = Field(ge=1, le=10_000_000, description="followers")
    spacing: float = Field(gt=0, le=BIG, description="distance between slots (m)")
    critic_w0: Num | list[Num] = Field(0.7, description="initial critic weights (one or L)")
    actor_w0: Num | list[Num] = Field(0.6, description="initial actor weights (one or L)")


class Followers(Strict):
    uavs: list[Follower] | None = Field(None, description="followers listed one by one")
    pattern: Pattern | None = Field(None, description="or generated: line, vee or grid")
    initial_error_fraction: float | None = Field(
        None, gt=0, lt=1, description="draw unlisted ω(0) uniformly inside this share of μ₀"
    )

    @model_validator(mode="after")
    def _exactly_one(self) -> "Followers":
        if (self.uavs is None) == (self.pattern is None):
            raise ValueError("give exactly one of uavs (a list) or pattern")
        if self.uavs is not None and not self.uavs:
            raise ValueError("uavs must list at least one follower")
        return self

    def count(self) -> int:
        if self.uavs is not None:
            return len(self.uavs)
        return self.pattern.count if self.pattern is not None else 0


class Formation(Strict):
    frame: Literal["world", "leader"] = Field(
        "world",
        description="where the slots (offsets) live: 'world' fixed north/east/up (the "
        "paper's constant offsets), 'leader' forward/right/up turning with the leader's "
        "course (see docs/design.md: a turn's onset is a step in a far slot's velocity)",
    )
    pitch: bool = Field(
        False,
        description="with frame = 'leader': the slots also pitch with the leader (forward "
        "along its velocity, up normal to it in its vertical plane; the slot's motion from "
        "course and pitch rates is the law's feed-forward); false: forward/right stay "
        "level and up stays vertical",
    )

    @model_validator(mode="after")
    def _pitch_needs_the_leader_frame(self) -> "Formation":
        if self.pitch and self.frame != "leader":
            raise ValueError("pitch = true needs frame = 'leader' (world slots do not turn)")
        return self


#: a directed edge [from, to] of the communication graph: 0 the leader, 1 … M the followers
#: (UAV numbers as in figures); information flows from → to
Edge = Annotated[list[Annotated[int, Field(ge=0, le=INT_MAX)]], Field(min_length=2, max_length=2)]
GraphKind = Literal["star", "chain", "tree"]


class Switch(Strict):
    at_s: float = Field(gt=0, le=36000, description="the graph in force from this time on (s)")
    graph: GraphKind | None = Field(None, description="star | chain | tree (or give edges)")
    edges: list[Edge] | None = Field(None, description="[from, to] pairs (0: the leader)")

    @model_validator(mode="after")
    def _one_graph(self) -> "Switch":
        if (self.graph is None) == (self.edges is None):
            raise ValueError("give exactly one of graph or edges")
        return self


class Communication(Strict):
    information: Literal["leader", "neighbours"] = Field(
        "leader",
        description="what each follower's error is formed from: 'leader' the leader's state "
        "(the paper's equations), 'neighbours' its in-neighbours' states over the graph "
        "(the normalised consensus error, docs/design.md); [link] then acts on every edge",
    )
    velocity: Literal["own", "estimate"] = Field(
        "own",
        description="the velocity a neighbour's message carries, the law's feed-forward: "
        "'own' the sender's (v, ψ, θ), 'estimate' its estimate of the leader's (a "
        "distributed observer); measured side by side in docs/formations.md",
    )
    graph: GraphKind = Field(
        "star",
        description="star: the leader to every follower; chain: leader → 1 → 2 → …; "
        "tree: binary, UAV k hears UAV k // 2 (UAV 1 the leader)",
    )
    edges: list[Edge] | None = Field(
        None, description="the graph as [from, to] pairs (0: the leader; replaces graph)"
    )
    switch: list[Switch] = Field(
        default_factory=list, description="later graphs, each from its at_s on (switching)"
    )

    @model_validator(mode="after")
    def _graph_or_edges(self) -> "Communication":
        # graph's default may stand beside edges (a written-out scenario holds both)
        if self.edges is not None and self.graph != "star":
            raise ValueError("give graph or edges, not both")
        times = [sw.at_s for sw in self.switch]
        if times != sorted(set(times)):
            raise ValueError("switch times at_s must increase")
        return self

    def schedule(self) -> list[tuple[float, str, GraphKind | None, list[list[int]] | None]]:
        """(from time s, field path, graph kind or None, edges or None) of every graph."""
        out: list[tuple[float, str, GraphKind | None, list[list[int]] | None]] = [
            (
                0.0,
                "communication.edges" if self.edges is not None else "communication.graph",
                None if self.edges is not None else self.graph,
                self.edges,
            )
        ]
        for j, sw in enumerate(self.switch):
            path = f"communication.switch.{j}." + ("edges" if sw.edges is not None else "graph")
            out.append((sw.at_s, path, sw.graph, sw.edges))
        return out


def check_edges(edges: list[list[int]], n: int) -> str | None:
    """Why `edges` is not a graph whose every follower 1 … n the leader (0) reaches, or
    None: endpoints in range, none into the leader, no self-loop or repeat, and a directed
    path from the leader to each follower (a spanning tree rooted at it)."""
    seen: set[tuple[int, int]] = set()
    out: dict[int, list[int]] = {}
    for a, b in edges:
        if a > n or b > n:
            return f"edge [{a}, {b}] names UAV {max(a, b)}; the followers are 1–{n} (0: the leader)"
        if b == 0:
            return f"edge [{a}, {b}] goes into the leader, which uses no one's state"
        if a == b:
            return f"edge [{a}, {b}] is a self-loop"
        if (a, b) in seen:
            return f"edge [{a}, {b}] is listed twice"
        seen.add((a, b))
        out.setdefault(a, []).append(b)
    reached = {0}
    todo = [0]
    while todo:
        for b in out.get(todo.pop(), []):
            if b not in reached:
                reached.add(b)
                todo.append(b)
    cut = [u for u in range(1, n + 1) if u not in reached]
    if cut:
        more = f" (and {len(cut) - 1} more: {cut[1:6]})" if len(cut) > 1 else ""
        return f"UAV {cut[0]} is cut off: no directed path from the leader (0) reaches it{more}"
    return None


class Safety(Strict):
    min_separation_m: float = Field(
        1.0,
        ge=0,
        le=BIG,
        description="closest two UAVs may come (m); `ppcrl run --strict` fails a run below it",
    )
    filter: bool = Field(
        False,
        description="keep every pair of followers, and each follower and the leader, at "
        "least min_separation_m apart: a control-barrier filter on the desired velocity "
        "(docs/safety.md); it wins over the funnel when they conflict",
    )
    filter_gain: float = Field(
        1.0,
        gt=0,
        le=100,
        description="the barrier's rate γ (1/s): d/dt(‖p_ij‖² − d²) ≥ −γ (‖p_ij‖² − d²)",
    )
    filter_margin_m: float = Field(
        0.5,
        ge=0,
        le=BIG,
        description="the filter keeps min_separation_m plus this (m): room for the "
        "autopilot's lag behind the filtered command",
    )


class Origin(Strict):
    latitude_deg: float = Field(34.25, ge=-90, le=90, description="of x = y = 0 (deg)")
    longitude_deg: float = Field(108.95, ge=-180, le=180, description="of x = y = 0 (deg)")
    altitude_m: float = Field(0.0, ge=-1e4, le=1e5, description="altitude of z = 0")


class Derived(dict):
    """What is computed from a scenario and kept on it (`Scenario._resolved`): never
    part of a comparison, so two equal scenarios stay equal whatever was derived."""

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Derived)


class Scenario(Strict):
    """A whole scenario: what `load_scenario` returns and `simulate` flies.

    Parameters
    ----------
    name, description : str
        Shown in tables, files and Tacview.
    sim, leader, autopilot, funnel, controller, envelope, disturbance, wind, sensors, \
navigation, link, actuators, plant, faults, origin, safety, formation, communication : model
        One per TOML table, each optional (defaults: `ppcrl scenario show --annotated`
        prints every field with its unit and frame; `ppcrl scenario schema` the JSON Schema).
    followers : Followers
        The followers, listed (`uavs`) or as a pattern (required).
    """

    #: the resolved run per controller kind (`ppcrl.engine.setup.resolve` fills it)
    _resolved: Derived = PrivateAttr(default_factory=Derived)
    name: Text = Field("custom", description="shown in tables, files and Tacview")
    description: Text = Field("", description="one line")
    sim: Sim = Field(default_factory=Sim)
    leader: Leader = Field(default_factory=Leader)
    autopilot: Autopilot = Field(default_factory=Autopilot)
    funnel: Funnel = Field(default_factory=Funnel)
    controller: Controller = Field(default_factory=Controller)
    envelope: Envelope = Field(default_factory=Envelope)
    disturbance: Disturbance = Field(default_factory=Disturbance)
    wind: Wind = Field(default_factory=Wind)
    sensors: Sensors = Field(default_factory=Sensors)
    navigation: Navigation = Field(default_factory=Navigation)
    link: Link = Field(default_factory=Link)
    actuators: Actuators = Field(default_factory=Actuators)
    plant: Plant = Field(default_factory=Plant)
    faults: Faults = Field(default_factory=Faults)
    origin: Origin = Field(default_factory=Origin)
    safety: Safety = Field(default_factory=Safety)
    formation: Formation = Field(default_factory=Formation)
    communication: Communication = Field(default_factory=Communication)
    followers: Followers

    @model_validator(mode="after")
    def _cross_checks(self) -> "Scenario":
        n = self.followers.count()
        for loss in self.faults.loss:
            if loss.uav > n:
                raise ValueError(
                    f"faults.loss uav {loss.uav} does not exist: UAVs are numbered 1–{n} "
                    f"(as in figures and tables) for {n} followers"
                )
        for at, path, _, edges in self.communication.schedule():
            if at >= self.sim.duration:
                raise ValueError(
                    f"{path.rsplit('.', 1)[0]}.at_s: {at:g} s is not before the run ends "
                    f"({self.sim.duration:g} s)"
                )
            # the graph is checked where it is used: with neighbour information
            used = self.communication.information == "neighbours"
            why = check_edges(edges, n) if edges is not None and used else None
            if why is not None:
                raise ValueError(f"{path}: {why}")
        sen = self.sensors
        if sen.gnss_rate_hz is not None:
            steps = 1.0 / (sen.gnss_rate_hz * self.sim.dt)
            if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6 * steps:
                raise ValueError(
                    f"sensors.gnss_rate_hz: {sen.gnss_rate_hz:g} Hz is not a whole number of "
                    f"steps of sim.dt = {self.sim.dt:g} s apart (1/(rate·dt) = {steps:.4g})"
                )
        if self.navigation.estimator == "kalman" and sen.noise_sigma_m <= 0:
            raise ValueError(
                "navigation.estimator: 'kalman' needs the fixes' accuracy, "
                "sensors.noise_sigma_m > 0 (m)"
            )
        comm = self.communication
        own = comm.information == "neighbours" and comm.velocity == "own"
        if own and self.formation.frame == "leader":
            raise ValueError(
                "communication.velocity: 'own' turns leader-frame slots by the "
                "neighbours' own courses, which carry their corrections, and is unstable "
                "(docs/formations.md); use 'estimate' in the leader frame"
            )
        nodes = self.controller.rbf.nodes
        items = self.followers.uavs or []
        for idx, f in enumerate(items):
            for name in ("critic_w0", "actor_w0"):
                w = getattr(f, name)
                if isinstance(w, list) and len(w) != nodes:
                    raise ValueError(
                        f"followers.uavs.{idx}.{name} must be a number or {nodes} numbers"
                    )
        return self
