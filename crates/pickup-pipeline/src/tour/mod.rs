//! `pickup tour`: the whole pick tour of a field (docs/TOUR.md).
//!
//! Every ball within reach is picked in an order of trips from the basket (at most
//! `task.capacity` balls each) that minimises the total time, and every leg between two
//! places is one whole-arm, smooth, verified motion ([`run::plan_leg`]): straight up over
//! `task.approach_height` off a ball or the basket, across, straight down onto the next.
//!
//! Leg costs are evaluated lazily. Every pair of places has an admissible lower bound
//! ([`bound::leg`]: the slowest joint's bang-bang time between the IK configurations, and the
//! vertical parts' bounds); the order is solved on the costs known so far (the real time of
//! every leg planned, the bound of every other), the legs of the chosen tour are planned for
//! real (in parallel), and this repeats until the chosen tour uses planned legs only (at most
//! [`MAX_ROUNDS`] rounds). With the exact solver the result is then optimal for the real leg
//! times: its cost is at most every other tour's cost under bounds that never exceed the
//! real times. Fields of at most [`PLAN_ALL_PAIRS_MAX`] balls plan every pair first.
//!
//! The legs of a tour share one IK branch (`task.branch`, the paper's elbow for `auto`), so
//! that consecutive legs meet in the same configuration; the joined trajectory (legs and
//! dwells) is verified as a whole ([`join::Joined`]).

pub mod bound;
pub mod join;
pub mod report;
pub mod reverse;

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use apf_plan::DistanceField;
use dh_kin::{Branch, Elbow};
use glam::DVec3;
use pick_tour::SearchOptions;
pub use pick_tour::{CostMatrix, Node, Order, Tour, TourProblem};

use rayon::prelude::*;

use crate::arm::ArmModel;
use crate::robot::{IkStart, Robot};
use crate::run::{self, Outcome, PipelineError, Verticals};
use crate::scenario::{BranchChoice, Motion, Scenario, ScenarioError, TourSpec};
use crate::verify::VerifyError;

/// Most rounds of the lazy evaluation (solve, plan the chosen tour's new legs).
pub const MAX_ROUNDS: usize = 64;

/// Perturbation restarts of the local search in the rounds before the first whose tour has
/// every leg timed (then the full [`SearchOptions::default`] search takes over).
pub const QUICK_RESTARTS: usize = 0;

/// Fields of at most this many balls plan every pair of places before ordering.
pub const PLAN_ALL_PAIRS_MAX: usize = 6;

/// Largest sample rate of a leg's own verification (Hz): its clearance is certified between
/// samples (Lipschitz bounds) and its limits checked on exact extrema, so a leg verified at
/// this rate is verified at any higher one; the joined trajectory is verified at the file's
/// `output.sample_rate`.
pub const LEG_SAMPLE_RATE_HZ: f64 = 100.0;

/// Places closer than this (m) are one place: the leg between them has no motion.
pub const SAME_PLACE: f64 = 1e-9;

/// Why a tour could not be planned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TourError {
    /// The scenario has no tour.
    #[error(
        "scenario `{scenario}` has no tour: add `task.basket` and [[balls]] (`pickup plan` \
         plans a start-goal scenario)"
    )]
    NoTour {
        /// Scenario name.
        scenario: String,
    },
    /// No ball can be picked (each one is listed with its reason).
    #[error("no ball can be picked: all {skipped} balls are out of reach or collide")]
    NoBall {
        /// Balls skipped.
        skipped: usize,
    },
    /// The pipeline rejected the scenario (invalid input).
    #[error("{0}")]
    Pipeline(#[from] PipelineError),
    /// The ordering failed.
    #[error("ordering: {0}")]
    Order(#[from] pick_tour::TourError),
    /// The thread pool could not be built.
    #[error("thread pool of {threads} threads: {message}")]
    Pool {
        /// Threads asked for.
        threads: usize,
        /// The pool's error.
        message: String,
    },
    /// Two consecutive legs do not meet in the same configuration.
    #[error(
        "the legs do not meet at {node}: joint {} differs by {gap:.3e} (limit {limit:e}), \
         position or velocity",
        .joint + 1
    )]
    Disjoint {
        /// The place where they meet.
        node: Node,
        /// The joint (0-based).
        joint: usize,
        /// The gap (rad or rad/s).
        gap: f64,
        /// [`join::JOIN_TOLERANCE`].
        limit: f64,
    },
    /// The joined trajectory could not be built.
    #[error("joined trajectory: {0}")]
    Trajectory(#[from] quintic::QuinticError),
    /// The joined trajectory could not be verified.
    #[error("verification of the joined trajectory: {0}")]
    Verify(#[from] VerifyError),
}

/// How `plan_tour` orders and runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TourOptions {
    /// The order: the exact optimum / local search, or nearest neighbour.
    pub order: Order,
    /// Seed of the local search (more than `pick_tour::EXACT_MAX_BALLS` balls).
    pub seed: u64,
    /// Threads planning legs (0: one per core).
    pub threads: usize,
    /// Fields of at most this many balls plan every pair of places before ordering
    /// ([`PLAN_ALL_PAIRS_MAX`] by default; 0 keeps the lazy evaluation for every field).
    pub plan_all_pairs_max: usize,
}

impl Default for TourOptions {
    fn default() -> Self {
        Self {
            order: Order::Optimal,
            seed: 1,
            threads: 0,
            plan_all_pairs_max: PLAN_ALL_PAIRS_MAX,
        }
    }
}

/// A ball left out of the tour, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    /// Its index in the file (`balls[i]`).
    pub ball: usize,
    /// Its position (m).
    pub position: DVec3,
    /// Why: out of reach, a pick pose in collision, or no leg to or from it.
    pub reason: String,
}

/// One leg of the tour.
#[derive(Debug, Clone)]
pub struct Leg {
    /// Where it starts (file ball indices).
    pub from: Node,
    /// Where it ends.
    pub to: Node,
    /// Its planned, verified motion; `None` when both ends are one place (no motion).
    pub outcome: Option<Arc<Outcome>>,
    /// Whether the motion is the verified time reverse of the leg planned the other way
    /// ([`reverse::reverse`]).
    pub reversed: bool,
}

/// Samples per vertical part at which [`vertical_deviation`] measures the tool.
pub const VERTICAL_SAMPLES: usize = 64;

/// Largest horizontal distance (m) of the tool from the vertical line through the start
/// during a leg's lift-off (the segments from the start whose path points are straight above
/// it) and through the goal during its descent, at [`VERTICAL_SAMPLES`] instants of each
/// segment: how vertical the smooth motion's vertical parts are.
#[must_use]
pub fn vertical_deviation(o: &Outcome) -> f64 {
    let (Some(&a), Some(&b)) = (o.path.first(), o.path.last()) else {
        return 0.0;
    };
    let above = |p: DVec3, end: DVec3| (p - end).truncate().length() < SAME_PLACE;
    let n = o.path.len();
    let lift = o.path.iter().take_while(|&&p| above(p, a)).count();
    let descent = o.path.iter().rev().take_while(|&&p| above(p, b)).count();
    let starts = o.trajectory.segment_starts();
    let ends: Vec<f64> = starts
        .iter()
        .skip(1)
        .copied()
        .chain([o.trajectory.total_duration()])
        .collect();
    let mut worst = 0.0f64;
    let vertical = (0..lift.saturating_sub(1).min(n - 1))
        .map(|s| (s, a))
        .chain((n.saturating_sub(descent)..n - 1).map(|s| (s, b)));
    for (seg, end) in vertical {
        let (Some(&t0), Some(&t1)) = (starts.get(seg), ends.get(seg)) else {
            continue;
        };
        for k in 0..=VERTICAL_SAMPLES {
            let t = t0 + (t1 - t0) * k as f64 / VERTICAL_SAMPLES as f64;
            let q = o.trajectory.sample_at(t).position;
            if let Ok(p) = o.robot.tool_position(&q) {
                worst = worst.max((p - end).truncate().length());
            }
        }
    }
    worst
}

impl Leg {
    /// Its duration (s).
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.outcome
            .as_ref()
            .map_or(0.0, |o| o.trajectory.total_duration())
    }
}

/// Everything `pickup tour` produces.
#[derive(Debug, Clone)]
pub struct TourOutcome {
    /// The scenario as the legs were planned (task start = home, goal = basket, the tour's
    /// branch, smooth motion unless the file chose one).
    pub scenario: Scenario,
    /// The robot.
    pub robot: Robot,
    /// The order asked for.
    pub order: Order,
    /// The tour (file ball indices), its total from the real leg times and the dwells.
    pub tour: Tour,
    /// Its legs in order (the last one basket to home).
    pub legs: Vec<Leg>,
    /// Balls left out.
    pub skipped: Vec<Skipped>,
    /// The nearest-neighbour tour on the real leg times (the comparison); `None` when it
    /// found no feasible tour.
    pub nearest: Option<Tour>,
    /// Rounds of the lazy evaluation.
    pub rounds: usize,
    /// Whether the last round's tour used planned legs only (then, with the exact solver,
    /// the tour is optimal for the real leg times).
    pub converged: bool,
    /// Legs planned for real.
    pub legs_planned: usize,
    /// True when the wall-clock safety net (`planner.time_limit`) stopped a planner run of
    /// any leg planned (its time then fed the ordering): the tour depends on the machine's
    /// speed (`apf_plan::Stats::time_limited`).
    pub time_limited: bool,
    /// Legs run as the verified time reverse of the other direction's plan
    /// ([`reverse::reverse`]) instead of being planned.
    pub legs_reversed: usize,
    /// Legs the ordering could use (every pair of places).
    pub pairs: usize,
    /// The real time (s) of every leg whose motion is known (file ball indices): planned,
    /// or the time of the planned reverse; `+inf` for a leg that could not be planned or did
    /// not verify.
    pub leg_times: BTreeMap<(Node, Node), f64>,
    /// The joined trajectory and its verification.
    pub joined: join::Joined,
}

impl TourOutcome {
    /// `true` when the joined trajectory passed every check.
    #[must_use]
    pub fn verified(&self) -> bool {
        self.joined.outcome.verified()
    }
}

/// The joint configurations of a place: at it and `approach_height` above it (rad).
#[derive(Debug, Clone)]
struct Place {
    at: DVec3,
    q: Vec<f64>,
    q_up: Vec<f64>,
}

/// A planned leg, or why it failed.
type Planned = Result<Arc<Outcome>, String>;

/// The tour's scenario: task start = home, goal = basket (the ground's touch points), one
/// branch, smooth motion unless the file chose one.
fn tour_scenario(scenario: &Scenario, tour: &TourSpec) -> Scenario {
    let mut s = scenario.clone();
    s.task.start = tour.home;
    s.task.goal = tour.basket;
    if s.task.branch == BranchChoice::Auto {
        s.task.branch = BranchChoice::ElbowUp;
    }
    if !scenario.gives("timing.motion") {
        s.timing.motion = Motion::Smooth;
    }
    s
}

/// The tour's IK branch (`None` for a custom chain's numeric IK).
fn tour_branch(s: &Scenario, robot: &Robot) -> Option<Branch> {
    robot.pitch_yaw()?;
    let up = Branch::PAPER;
    Some(match s.task.branch {
        BranchChoice::ElbowDown => Branch {
            elbow: Elbow::Negative,
            ..up
        },
        _ => up,
    })
}

/// The configurations of a place, or why there are none: IK at the place and at the top of
/// its vertical part, each pose clear of obstacles, ground and itself. The paper's arm takes
/// the tour's branch at both; a custom chain, at the place its first clear solution
/// ([`run::first_clear_configuration`], where its legs start: `run::plan_leg`), and at the
/// top the solution the IK reaches from it up the vertical part (the first numeric solution
/// where none is clear, for the error).
fn place(
    s: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    branch: Option<Branch>,
    at: DVec3,
    height: f64,
) -> Result<Place, String> {
    let f = crate::display::Format::new(s.units);
    let up = at + DVec3::Z * height;
    let mut qs: Vec<Vec<f64>> = Vec::with_capacity(2);
    let clear = run::first_clear_configuration(s, robot, model, at);
    for (what, p) in [("the pick pose", at), ("the top of the approach", up)] {
        let start = match (&clear, qs.first()) {
            (Some(q), None) => IkStart::Configuration(q.clone()),
            (Some(_), Some(below)) => IkStart::Configuration(below.clone()),
            (None, _) => IkStart::Branch(branch),
        };
        let q = robot
            .path_ik_on(&[p], s.task.tool, &start)
            .map_err(|e| {
                let why = crate::display::kin_error(&f, &e.source);
                format!("{what} {} is out of reach: {why}", f.point(p))
            })?
            .remove(0);
        let check = model
            .check(&q)
            .map_err(|e| format!("{what} {}: {e}", f.point(p)))?;
        if let Some((shortfall, r)) = check.worst(s.planner.clearance)
            && shortfall < 0.0
        {
            return Err(format!(
                "{what} {} collides: {} ({} short of the required clearance)",
                f.point(p),
                r.contact.describe(),
                f.length(-shortfall)
            ));
        }
        qs.push(q);
    }
    let q_up = qs.pop().unwrap_or_default();
    let q = qs.pop().unwrap_or_default();
    Ok(Place { at, q, q_up })
}

/// Plans the leg between two places with the tour's scenario, and whether the wall-clock
/// safety net stopped any of its planner runs (whatever the leg's result: a leg the clock
/// failed changes the ordering too). A motion that does not verify is a failure (with its
/// violations), and so is one that does not start and end in the places' configurations
/// (a custom chain's path IK, continued along the leg, can arrive in another of the arm's
/// shapes): consecutive legs must meet ([`join::JOIN_TOLERANCE`]).
fn plan_one(base: &Scenario, a: &Place, b: &Place, height: f64) -> (Planned, bool) {
    let mut s = base.clone();
    s.task.start = a.at;
    s.task.goal = b.at;
    // Certified between samples either way; the joined trajectory is verified at the
    // file's rate.
    s.output.sample_rate = s.output.sample_rate.min(LEG_SAMPLE_RATE_HZ);
    let v = Verticals {
        lift: height,
        descent: height,
    };
    let result = run::plan_leg(&s, v);
    let clocked = match &result {
        Ok(o) => o.planner.plan.stats.time_limited,
        Err(run::PipelineError::NotReached { run, .. }) => run.plan.stats.time_limited,
        Err(_) => false,
    };
    let planned = match result {
        Ok(o) if o.verified() => match off_place(&o, a, b) {
            None => Ok(Arc::new(o)),
            Some(why) => Err(why),
        },
        Ok(o) => Err(format!(
            "its motion fails verification: {}",
            o.verification.violations(s.units).join("; ")
        )),
        Err(e) => Err(e.to_string()),
    };
    (planned, clocked)
}

/// Why a leg's motion does not start in `a`'s configuration or end in `b`'s (the largest
/// joint difference beyond [`join::JOIN_TOLERANCE`]), or `None` when it does.
fn off_place(o: &Outcome, a: &Place, b: &Place) -> Option<String> {
    let f = crate::display::Format::new(o.scenario.units);
    let ends = [
        ("starts", o.joints.first(), &a.q),
        ("ends", o.joints.last(), &b.q),
    ];
    for (what, q, place) in ends {
        let q = q?;
        let (joint, gap) = join::gap(q, place);
        if gap > join::JOIN_TOLERANCE || q.len() != place.len() {
            return Some(format!(
                "its motion {what} in another arm configuration than the place's (joint {} \
                 differs by {})",
                joint + 1,
                f.angle(gap)
            ));
        }
    }
    None
}

/// The lazy evaluation's state: the places, the tour's scenario and every leg planned.
///
/// Legs are keyed by [`Lazy::key`]: file ball indices, and home written as the basket when
/// both are one place (their legs are one motion). Each unordered pair is planned once, in
/// its canonical direction (the smaller node first), whichever direction a tour asks for
/// first, so that a leg's time does not depend on the order the lazy evaluation met it in;
/// the other direction is its time reverse ([`reverse`]), verified on its own before a tour
/// is accepted with it. A direction is planned for real when the canonical one failed, is
/// not at rest at its ends, or its reverse did not verify.
struct Lazy<'a> {
    base: &'a Scenario,
    spec: &'a TourSpec,
    limits: Vec<(f64, f64)>,
    home: Place,
    basket: Place,
    /// Places of the balls (file indices), `None` for a skipped ball.
    balls: Vec<Option<Place>>,
    /// Every leg planned for real.
    planned: BTreeMap<(Node, Node), Planned>,
    /// Whether the wall-clock safety net stopped a planner run of any leg planned.
    time_limited: bool,
    /// Every leg reversed from the other direction's plan: verified (`Ok`), or why not
    /// (then it is planned for real).
    reversed: BTreeMap<(Node, Node), Planned>,
    rounds: usize,
}

/// What one lazy ordering ended with.
enum Ordered {
    /// A tour (local indices) and whether it uses planned legs only.
    Tour(Tour, bool),
    /// The ordering found no feasible tour: this ball (local index) has no possible leg in or
    /// out, with the first failure's reason.
    Stuck(usize, String),
}

impl Lazy<'_> {
    fn place(&self, node: Node) -> &Place {
        match node {
            Node::Home => &self.home,
            Node::Basket => &self.basket,
            Node::Ball(i) => self.balls[i].as_ref().unwrap_or(&self.home),
        }
    }

    fn same_place(&self, from: Node, to: Node) -> bool {
        (self.place(from).at - self.place(to).at).length() < SAME_PLACE
    }

    /// The key of a leg (file indices): home as the basket when they are one place.
    fn key(&self, from: Node, to: Node) -> (Node, Node) {
        let alias = |n: Node| {
            if n == Node::Home && self.same_place(Node::Home, Node::Basket) {
                Node::Basket
            } else {
                n
            }
        };
        (alias(from), alias(to))
    }

    /// The planned leg (key) whose reverse gives `key`'s motion, when there is one: `key`
    /// is not canonical, the canonical direction is planned, verified and at rest at its
    /// ends, and its reverse did not fail verification.
    fn reverse_source(&self, (a, b): (Node, Node)) -> Option<&Arc<Outcome>> {
        if a < b || matches!(self.reversed.get(&(a, b)), Some(Err(_))) {
            return None;
        }
        match self.planned.get(&(b, a)) {
            Some(Ok(o)) if reverse::reversible(o) => Some(o),
            _ => None,
        }
    }

    /// The motion known of a leg (key): planned, or reversed and verified.
    fn known(&self, key: (Node, Node)) -> Option<&Planned> {
        self.planned
            .get(&key)
            .or_else(|| self.reversed.get(&key).filter(|r| r.is_ok()))
    }

    /// The cost known of a leg (file indices): its real time (planned, or the time of the
    /// planned reverse), +inf when it failed, its lower bound when not planned, 0 between
    /// one place.
    fn cost(&self, from: Node, to: Node) -> f64 {
        if self.same_place(from, to) {
            return 0.0;
        }
        let key = self.key(from, to);
        match self.known(key) {
            Some(Ok(o)) => o.trajectory.total_duration(),
            Some(Err(_)) => f64::INFINITY,
            None => match self.reverse_source(key) {
                Some(o) => o.trajectory.total_duration(),
                None => {
                    let (a, b) = (self.place(from), self.place(to));
                    bound::leg(&a.q, &a.q_up, &b.q_up, &b.q, &self.limits)
                }
            },
        }
    }

    /// Every leg (file indices) of `legs` whose time is known, with its time.
    fn known_times(&self, legs: &[(Node, Node)]) -> BTreeMap<(Node, Node), f64> {
        legs.iter()
            .filter(|&&(a, b)| {
                let key = self.key(a, b);
                !self.same_place(a, b)
                    && (self.known(key).is_some() || self.reverse_source(key).is_some())
            })
            .map(|&(a, b)| ((a, b), self.cost(a, b)))
            .collect()
    }

    /// Every leg an ordering of `kept` can use (file indices).
    fn pairs(kept: &[usize]) -> Vec<(Node, Node)> {
        let mut out = vec![(Node::Basket, Node::Home)];
        for &i in kept {
            out.extend([
                (Node::Home, Node::Ball(i)),
                (Node::Basket, Node::Ball(i)),
                (Node::Ball(i), Node::Basket),
            ]);
            out.extend(
                kept.iter()
                    .filter(|&&j| j != i)
                    .map(|&j| (Node::Ball(i), Node::Ball(j))),
            );
        }
        out
    }

    fn matrix(&self, kept: &[usize]) -> Result<CostMatrix, pick_tour::TourError> {
        let mut c = CostMatrix::new(kept.len())?;
        let file = |n: Node| match n {
            Node::Ball(k) => Node::Ball(kept[k]),
            other => other,
        };
        let local: Vec<Node> = [Node::Home, Node::Basket]
            .into_iter()
            .chain((0..kept.len()).map(Node::Ball))
            .collect();
        for &from in &local {
            for &to in &local {
                // Home is only ever reached from the basket, at the end.
                let used = from != to && (to != Node::Home || from == Node::Basket);
                if used {
                    c.set(from, to, self.cost(file(from), file(to)))?;
                }
            }
        }
        Ok(c)
    }

    /// The keys of the legs of `legs` (file indices) with a motion and none known yet.
    fn open(&self, legs: &[(Node, Node)]) -> BTreeSet<(Node, Node)> {
        legs.iter()
            .filter(|&&(a, b)| !self.same_place(a, b))
            .map(|&(a, b)| self.key(a, b))
            .filter(|&k| self.known(k).is_none())
            .collect()
    }

    /// Plans the legs of `legs` (file indices) whose time is not known, in parallel
    /// (collected in order: the same for any thread count): the canonical direction of a
    /// pair, or the asked one where that cannot be reversed.
    fn plan(&mut self, legs: &[(Node, Node)]) {
        let keys = self.open(legs);
        let todo: BTreeSet<(Node, Node)> = keys
            .iter()
            .map(|&(a, b)| {
                let canonical_open = a > b && !self.planned.contains_key(&(b, a));
                let reverse_failed = matches!(self.reversed.get(&(a, b)), Some(Err(_)));
                if canonical_open && !reverse_failed {
                    (b, a)
                } else {
                    (a, b)
                }
            })
            .filter(|k| !self.planned.contains_key(k) && self.reverse_source(*k).is_none())
            .collect();
        let todo: Vec<(Node, Node)> = todo.into_iter().collect();
        let results: Vec<(Planned, bool)> = todo
            .par_iter()
            .map(|&(a, b)| {
                plan_one(
                    self.base,
                    self.place(a),
                    self.place(b),
                    self.spec.approach_height,
                )
            })
            .collect();
        self.time_limited |= results.iter().any(|r| r.1);
        self.planned
            .extend(todo.into_iter().zip(results.into_iter().map(|r| r.0)));
    }

    /// Reverses and verifies, in parallel, every leg of `legs` (file indices) whose time is
    /// known from the other direction's plan only; one that fails is planned for real the
    /// next time it is asked for. Returns whether every leg of `legs` now has a motion.
    fn reverse(&mut self, legs: &[(Node, Node)]) -> bool {
        let flips: Vec<(Node, Node)> = self
            .open(legs)
            .into_iter()
            .filter(|&k| self.reverse_source(k).is_some())
            .collect();
        let results: Vec<Planned> = flips
            .par_iter()
            .map(|&k| match self.reverse_source(k) {
                Some(o) => reverse::reverse(o).and_then(|r| {
                    if r.verified() {
                        Ok(Arc::new(r))
                    } else {
                        Err(format!(
                            "the reverse of its motion fails verification: {}",
                            r.verification.violations(r.scenario.units).join("; ")
                        ))
                    }
                }),
                None => Err("no motion to reverse".to_string()),
            })
            .collect();
        self.reversed.extend(flips.into_iter().zip(results));
        self.open(legs).is_empty()
    }

    /// Orders `kept` (file indices) lazily with `order`.
    fn order(
        &mut self,
        kept: &[usize],
        order: Order,
        seed: u64,
    ) -> Result<Ordered, pick_tour::TourError> {
        let problem = TourProblem::new(kept.len())?
            .with_capacity(self.spec.capacity)?
            .with_dwell(self.spec.dwell)?;
        let file = |(a, b): (Node, Node)| {
            let f = |n: Node| match n {
                Node::Ball(k) => Node::Ball(kept[k]),
                other => other,
            };
            (f(a), f(b))
        };
        let mut last = None;
        // Beyond the exact solver, the rounds search with fewer restarts until their tour's
        // legs are all timed; from then on with the full search, whose tour is the answer.
        let mut quick = order == Order::Optimal && kept.len() > pick_tour::EXACT_MAX_BALLS;
        let quick_options = SearchOptions::default().with_restarts(QUICK_RESTARTS)?;
        for _ in 0..2 * MAX_ROUNDS {
            if self.rounds >= MAX_ROUNDS {
                break;
            }
            let c = self.matrix(kept)?;
            let solved = if quick {
                pick_tour::local_search(&problem, &c, seed, &quick_options)
            } else {
                pick_tour::solve(&problem, &c, order, seed)
            };
            let tour = match solved {
                Ok(t) => t,
                Err(e) => return self.stuck(kept).unwrap_or(Err(e)),
            };
            let legs: Vec<(Node, Node)> = tour.legs().into_iter().map(file).collect();
            // Every leg's time known: the tour is accepted once its reversed legs verify
            // (only the chosen tour's reverses are checked, not every candidate's).
            let timed = self
                .open(&legs)
                .iter()
                .all(|&k| self.reverse_source(k).is_some());
            if timed && quick {
                quick = false;
                continue;
            }
            if timed && self.reverse(&legs) {
                return Ok(Ordered::Tour(tour, true));
            }
            self.rounds += 1;
            self.plan(&legs);
            last = Some(tour);
        }
        // Not converged: the last tour, on its real times.
        let Some(tour) = last else {
            return Err(pick_tour::TourError::TooManyBalls {
                balls: kept.len(),
                limit: 0,
            });
        };
        // Its legs timed by a reverse get their motion (one whose reverse fails is planned).
        let legs: Vec<(Node, Node)> = tour.legs().into_iter().map(file).collect();
        if !self.reverse(&legs) {
            self.plan(&legs);
        }
        let c = self.matrix(kept)?;
        match pick_tour::evaluate(&problem, &c, &tour.trips) {
            Ok(total) => Ok(Ordered::Tour(
                Tour {
                    trips: tour.trips,
                    total,
                },
                false,
            )),
            Err(e) => self.stuck(kept).unwrap_or(Err(e)),
        }
    }

    /// A ball of `kept` every leg into or out of which failed, with the first failure.
    fn stuck(&self, kept: &[usize]) -> Option<Result<Ordered, pick_tour::TourError>> {
        for (k, &i) in kept.iter().enumerate() {
            let ins: Vec<Node> = [Node::Home, Node::Basket]
                .into_iter()
                .chain(kept.iter().filter(|&&j| j != i).map(|&j| Node::Ball(j)))
                .collect();
            let outs: Vec<Node> = std::iter::once(Node::Basket)
                .chain(kept.iter().filter(|&&j| j != i).map(|&j| Node::Ball(j)))
                .collect();
            let failed = |legs: Vec<(Node, Node)>| {
                let mut first = None;
                for leg in legs {
                    match self.planned.get(&self.key(leg.0, leg.1)) {
                        Some(Err(e)) => {
                            first.get_or_insert_with(|| {
                                format!("no leg {} -> {} could be planned: {e}", leg.0, leg.1)
                            });
                        }
                        _ => return None,
                    }
                }
                first
            };
            let into = failed(ins.iter().map(|&n| (n, Node::Ball(i))).collect());
            let out = failed(outs.iter().map(|&n| (Node::Ball(i), n)).collect());
            if let Some(reason) = into.or(out) {
                return Some(Ok(Ordered::Stuck(k, reason)));
            }
        }
        None
    }
}

/// Plans the whole tour of a validated tour scenario ([`run::load_checked`]).
///
/// # Errors
/// [`TourError`]: no tour, no ball within reach, invalid input (the home or the basket out of
/// reach or in collision), an ordering or join failure.
pub fn plan_tour(scenario: &Scenario, options: TourOptions) -> Result<TourOutcome, TourError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|e| TourError::Pool {
            threads: options.threads,
            message: e.to_string(),
        })?;
    pool.install(|| plan_tour_here(scenario, options))
}

fn invalid(s: &Scenario, key: &str, message: String) -> TourError {
    TourError::Pipeline(PipelineError::Invalid(ScenarioError {
        origin: s.name.clone(),
        diagnostics: vec![s.diagnostic(key, message)],
    }))
}

/// The places of a tour: home, the basket, every ball (`None` when skipped, with why).
struct Places {
    home: Place,
    basket: Place,
    balls: Vec<Option<Place>>,
    skipped: Vec<Skipped>,
    limits: Vec<(f64, f64)>,
}

/// Runs `f` on the tour's scenario, robot, arm model and places.
fn with_places<R>(
    scenario: &Scenario,
    f: impl FnOnce(&TourSpec, &Scenario, &Robot, &ArmModel<'_>, Places) -> Result<R, TourError>,
) -> Result<R, TourError> {
    let spec = scenario.tour.as_ref().ok_or_else(|| TourError::NoTour {
        scenario: scenario.name.clone(),
    })?;
    let base = tour_scenario(scenario, spec);
    let robot_spec = base.robot.as_ref().ok_or_else(|| PipelineError::NoRobot {
        scenario: base.name.clone(),
    })?;
    let robot = Robot::from_spec(robot_spec).map_err(|e| invalid(&base, "robot", e.to_string()))?;
    with_model(&base, &robot, |model| {
        let places = places_of(spec, &base, &robot, model)?;
        f(spec, &base, &robot, model, places)
    })?
}

/// Runs `f` on the whole-arm model of the tour's scenario `base` (its obstacles, the ground
/// touched only at home and the basket).
fn with_model<R>(
    base: &Scenario,
    robot: &Robot,
    f: impl FnOnce(&ArmModel<'_>) -> R,
) -> Result<R, TourError> {
    let fields = run::obstacle_fields(&base.obstacles).map_err(PipelineError::from)?;
    let (keys, ground) = run::split_obstacles(&base.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model = run::arm_model(base, robot, &refs, keys, ground)?;
    Ok(f(&model))
}

/// The places of a tour: home, the basket (either out of reach or in collision is invalid
/// input) and every ball (skipped with its reason when it cannot be picked).
fn places_of(
    spec: &TourSpec,
    base: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
) -> Result<Places, TourError> {
    let branch = tour_branch(base, robot);
    let h = spec.approach_height;
    let home = place(base, robot, model, branch, spec.home, h)
        .map_err(|e| invalid(base, "task.home", format!("home: {e}")))?;
    let basket = place(base, robot, model, branch, spec.basket, h)
        .map_err(|e| invalid(base, "task.basket", format!("the basket: {e}")))?;
    let mut skipped = Vec::new();
    let mut balls = Vec::with_capacity(spec.balls.len());
    for (i, &p) in spec.balls.iter().enumerate() {
        match place(base, robot, model, branch, p, h) {
            Ok(pl) => balls.push(Some(pl)),
            Err(reason) => {
                skipped.push(Skipped {
                    ball: i,
                    position: p,
                    reason,
                });
                balls.push(None);
            }
        }
    }
    let limits = robot
        .max_velocity
        .iter()
        .zip(&robot.max_acceleration)
        .map(|(&v, &a)| (v, a))
        .collect();
    Ok(Places {
        home,
        basket,
        balls,
        skipped,
        limits,
    })
}

/// The ordering problem of a tour scenario on the legs' lower bounds ([`bound::leg`], no leg
/// planned): the file indices of the balls within reach, the problem and the bound matrix
/// over them. What the study (docs/TOUR.md) orders many fields on.
///
/// # Errors
/// As [`plan_tour`] for the scenario and its places.
pub fn bound_costs(
    scenario: &Scenario,
) -> Result<(Vec<usize>, TourProblem, CostMatrix), TourError> {
    with_places(scenario, |spec, base, _, _, places| {
        let lazy = Lazy {
            base,
            spec,
            limits: places.limits,
            home: places.home,
            basket: places.basket,
            balls: places.balls,
            planned: BTreeMap::new(),
            time_limited: false,
            reversed: BTreeMap::new(),
            rounds: 0,
        };
        let kept: Vec<usize> = (0..spec.balls.len())
            .filter(|&i| lazy.balls[i].is_some())
            .collect();
        let problem = TourProblem::new(kept.len())?
            .with_capacity(spec.capacity)?
            .with_dwell(spec.dwell)?;
        let c = lazy.matrix(&kept)?;
        Ok((kept, problem, c))
    })
}

fn plan_tour_here(scenario: &Scenario, options: TourOptions) -> Result<TourOutcome, TourError> {
    with_places(scenario, |spec, base, robot, _, places| {
        plan_with(spec, base, robot, places, options)
    })
}

fn plan_with(
    spec: &TourSpec,
    base: &Scenario,
    robot: &Robot,
    places: Places,
    options: TourOptions,
) -> Result<TourOutcome, TourError> {
    let Places {
        home,
        basket,
        balls,
        mut skipped,
        limits,
    } = places;
    let mut lazy = Lazy {
        base,
        spec,
        limits,
        home,
        basket,
        balls,
        planned: BTreeMap::new(),
        time_limited: false,
        reversed: BTreeMap::new(),
        rounds: 0,
    };
    let mut kept: Vec<usize> = (0..spec.balls.len())
        .filter(|&i| lazy.balls[i].is_some())
        .collect();
    if kept.len() <= options.plan_all_pairs_max {
        lazy.plan(&Lazy::pairs(&kept));
    }
    // Each pass either orders the kept balls or skips one of them.
    let (local, converged) = loop {
        if kept.is_empty() {
            return Err(TourError::NoBall {
                skipped: skipped.len(),
            });
        }
        match lazy.order(&kept, options.order, options.seed)? {
            Ordered::Tour(t, converged) => break (t, converged),
            Ordered::Stuck(k, reason) => {
                let ball = kept.remove(k);
                skipped.push(Skipped {
                    ball,
                    position: spec.balls[ball],
                    reason,
                });
            }
        }
    };
    skipped.sort_by_key(|s| s.ball);
    let to_file = |t: Tour| Tour {
        trips: t
            .trips
            .iter()
            .map(|trip| trip.iter().map(|&k| kept[k]).collect())
            .collect(),
        total: t.total,
    };
    let tour = to_file(local);
    let legs: Vec<Leg> = tour
        .legs()
        .into_iter()
        .map(|(from, to)| Leg {
            from,
            to,
            outcome: lazy
                .known(lazy.key(from, to))
                .and_then(|p| p.as_ref().ok())
                .cloned(),
            reversed: !lazy.planned.contains_key(&lazy.key(from, to))
                && lazy.reversed.contains_key(&lazy.key(from, to)),
        })
        .collect();
    // The nearest-neighbour comparison and the joined trajectory's verification (serial,
    // at the file's rate) are independent: with two threads or more they run side by side
    // (the arm model is not `Sync`, so the verification builds its own).
    let q_home = lazy.home.q.clone();
    let (nearest, joined) = rayon::join(
        || -> Result<Option<Tour>, TourError> {
            if options.order == Order::Nearest {
                return Ok(Some(tour.clone()));
            }
            Ok(match lazy.order(&kept, Order::Nearest, options.seed)? {
                Ordered::Tour(t, _) => Some(to_file(t)),
                Ordered::Stuck(..) => None,
            })
        },
        || {
            with_model(base, robot, |model| {
                join::join(base, robot, model, &q_home, &legs, spec.dwell)
            })?
        },
    );
    let (nearest, joined) = (nearest?, joined?);
    Ok(TourOutcome {
        pairs: Lazy::pairs(&kept).len(),
        leg_times: lazy.known_times(&Lazy::pairs(&kept)),
        legs_planned: lazy.planned.len(),
        time_limited: lazy.time_limited,
        legs_reversed: lazy.reversed.values().filter(|r| r.is_ok()).count(),
        rounds: lazy.rounds,
        scenario: base.clone(),
        robot: robot.clone(),
        order: options.order,
        tour,
        legs,
        skipped,
        nearest,
        converged,
        joined,
    })
}
