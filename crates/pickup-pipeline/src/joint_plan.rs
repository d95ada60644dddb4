//! The joint-space route of `plan`: [`apf_plan::RrtConnect`] over joint angles, with the whole
//! arm's clearance ([`ArmModel`]) as its configuration space ([`ArmSpace`]).
//!
//! Beyond the paper (docs/PAPER.md §5 plans the tool point only). `run::plan` takes this route
//! where no tool-space plan verifies: the tool may tilt between the ends, the elbow may change
//! branch, and any chain (the paper's arm or a custom one) can use it, since it needs IK at the
//! two ends only.
//!
//! # Soundness of the edges
//!
//! The clearance of a configuration is the worst reading of [`ArmModel::check`] against its
//! requirement ([`crate::arm::ArmCheck::worst`]: obstacle clearance minus `planner.clearance`,
//! the ground and self slacks): each reading changes by at most the distance the arm travels
//! (crate::arm's module docs), so their minimum does too. Along the straight joint-space segment
//! `a`-`b` no arm point moves farther than `sum_j r_j |b_j - a_j|`, with `r_j` =
//! `Chain::axis_radii` (the bound verification uses between samples): that is
//! [`ArmSpace::travel_bound`], and RRT-Connect certifies every edge with it. A rest-to-rest
//! trajectory follows these joint-space lines exactly, so the certificate carries over to the
//! executed motion; verification checks it independently anyway.

use apf_plan::{ConfigSpace, JointPlan, PlanError, RrtConnect, RrtConnectOptions};

use crate::arm::ArmModel;

/// Longest extension of the joint-space search (m, Euclidean in the scaled coordinates of
/// [`ArmSpace`], about the arm's travel).
pub const JOINT_STEP: f64 = 0.04;

/// Smallest scale of a joint's coordinate in [`ArmSpace`] (m per rad): a joint that moves
/// (almost) nothing, such as a tool roll, still counts in the search's metric.
pub const MIN_JOINT_SCALE: f64 = 0.05;

/// Most iterations of one joint-space search (one pair of end configurations): the
/// deterministic budget that ends it (`planner.time_limit` is only the safety net;
/// docs/BENCHMARKS.md, "Deterministic budgets").
pub const JOINT_MAX_ITERATIONS: usize = 3000;

/// Most halvings of an inconclusive joint-space edge piece: a piece of [`JOINT_STEP`] is
/// certified down to about 2.4e-6 m, so that edges near a reading of almost zero (the tool tip
/// resting on the ground at an end) can still be certified.
pub const JOINT_MAX_DEPTH: u32 = 14;

/// Rounds of random certified shortcuts after the greedy one
/// ([`RrtConnectOptions::smoothing_rounds`]).
pub const JOINT_SMOOTHING_ROUNDS: usize = 150;

/// Clearance (m) beyond the requirement that the joint-space path keeps where its ends allow
/// (at most half of each end's own): room for verification, which samples the executed
/// motion differently and cannot certify a reading that touches zero.
pub const JOINT_MARGIN: f64 = 1e-3;

/// Most pairs of end configurations (start branch, goal branch) tried, nearest pairs first.
pub const MAX_END_PAIRS: usize = 4;

/// The whole arm's configuration space in scaled coordinates `u_j = s_j q_j` (m), with
/// `s_j = max(r_j, MIN_JOINT_SCALE)` and `r_j` the chain's axis radii, so that the search's
/// Euclidean metric, its step and its shortcuts weigh each joint by how far it moves the arm:
/// the chain's joint limits (widened by [`dh_kin::LIMIT_TOLERANCE`], as every limit check
/// allows), scaled; the worst whole-arm reading as the clearance; the travel bound
/// `sum_j r_j |dq_j| = sum_j (r_j / s_j) |du_j|` (module docs).
#[derive(Debug, Clone)]
pub struct ArmSpace<'a> {
    model: &'a ArmModel<'a>,
    bounds: Vec<(f64, f64)>,
    radii: Vec<f64>,
    scale: Vec<f64>,
}

impl<'a> ArmSpace<'a> {
    /// The space of `model`'s chain.
    #[must_use]
    pub fn new(model: &'a ArmModel<'a>) -> Self {
        let chain = model.chain();
        let radii = chain.axis_radii();
        let scale: Vec<f64> = radii.iter().map(|r| r.max(MIN_JOINT_SCALE)).collect();
        let bounds = chain
            .joints()
            .iter()
            .zip(&scale)
            .map(|(j, s)| {
                (
                    s * (j.min - dh_kin::LIMIT_TOLERANCE),
                    s * (j.max + dh_kin::LIMIT_TOLERANCE),
                )
            })
            .collect();
        Self {
            model,
            bounds,
            radii,
            scale,
        }
    }

    /// The scaled coordinates (m) of joint angles `q` (rad).
    #[must_use]
    pub fn to_coordinates(&self, q: &[f64]) -> Vec<f64> {
        q.iter().zip(&self.scale).map(|(q, s)| q * s).collect()
    }

    /// The joint angles (rad) of scaled coordinates `u` (m).
    #[must_use]
    pub fn to_angles(&self, u: &[f64]) -> Vec<f64> {
        u.iter().zip(&self.scale).map(|(u, s)| u / s).collect()
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &ArmModel<'a> {
        self.model
    }
}

impl ConfigSpace for ArmSpace<'_> {
    fn dim(&self) -> usize {
        self.bounds.len()
    }

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn clearance(&self, u: &[f64]) -> f64 {
        match self.model.check(&self.to_angles(u)) {
            Ok(c) => c
                .worst(self.model.clearance())
                .map_or(f64::INFINITY, |(shortfall, _)| shortfall),
            Err(_) => f64::NEG_INFINITY,
        }
    }

    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        self.radii
            .iter()
            .zip(&self.scale)
            .zip(a.iter().zip(b))
            .map(|((r, s), (x, y))| r / s * (y - x).abs())
            .sum()
    }
}

/// Euclidean distance of two coordinate vectors.
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x) * (y - x))
        .sum::<f64>()
        .sqrt()
}

/// What [`plan_joint_space`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSearch {
    /// The first run that reached its goal (its path in rad, its statistics in the scaled
    /// coordinates of [`ArmSpace`]); `None` when none did (or there was no pair).
    pub plan: Option<JointPlan>,
    /// True when the wall-clock safety net stopped any of the runs tried
    /// ([`apf_plan::JointStats::time_limited`]): the result then depends on the machine's
    /// speed.
    pub time_limited: bool,
}

/// Plans a whole-arm motion in joint space from one of `starts` to one of `goals` (end
/// configurations, rad; the caller's IK solutions): the pairs nearest first, at most
/// [`MAX_END_PAIRS`], each with [`RrtConnect`] ([`JOINT_STEP`], [`JOINT_MAX_ITERATIONS`],
/// [`JOINT_MAX_DEPTH`], greedy and then [`JOINT_SMOOTHING_ROUNDS`] random certified
/// shortcuts; margin [`JOINT_MARGIN`] or half the ends' clearance, beyond the requirement the
/// clearance holds), seeded from `seed` (the pair's rank added). The iteration and smoothing
/// budgets stop each run (deterministic); `time_budget_s` (s) per pair is only the
/// wall-clock safety net. Returns the first run that reaches its goal, and whether the clock
/// stopped any run.
///
/// # Errors
/// [`PlanError`] for end configurations the planner rejects (wrong length, outside the joint
/// limits, non-finite).
pub fn plan_joint_space(
    space: &ArmSpace<'_>,
    starts: &[Vec<f64>],
    goals: &[Vec<f64>],
    seed: u64,
    time_budget_s: f64,
) -> Result<JointSearch, PlanError> {
    let (starts, goals): (Vec<_>, Vec<_>) = (
        starts.iter().map(|q| space.to_coordinates(q)).collect(),
        goals.iter().map(|q| space.to_coordinates(q)).collect(),
    );
    let mut pairs: Vec<(f64, &Vec<f64>, &Vec<f64>)> = starts
        .iter()
        .flat_map(|s| goals.iter().map(move |g| (distance(s, g), s, g)))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut time_limited = false;
    for (rank, (_, start, goal)) in pairs.into_iter().take(MAX_END_PAIRS).enumerate() {
        let ends = space.clearance(start).min(space.clearance(goal));
        let margin = if ends >= 0.0 {
            JOINT_MARGIN.min(0.5 * ends)
        } else {
            0.0
        };
        let planner = RrtConnect::new(RrtConnectOptions {
            seed: seed.wrapping_add(rank as u64),
            max_iterations: JOINT_MAX_ITERATIONS,
            time_budget_s,
            step: JOINT_STEP,
            margin,
            max_depth: JOINT_MAX_DEPTH,
            shortcut: true,
            smoothing_rounds: JOINT_SMOOTHING_ROUNDS,
        })?;
        let mut plan = planner.plan(space, start, goal)?;
        time_limited |= plan.stats.time_limited;
        if plan.status.is_reached() {
            plan.path = plan.path.iter().map(|u| space.to_angles(u)).collect();
            return Ok(JointSearch {
                plan: Some(plan),
                time_limited,
            });
        }
    }
    Ok(JointSearch {
        plan: None,
        time_limited,
    })
}
