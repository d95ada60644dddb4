//! The joint-space route of `plan`: [`apf_plan::RrtConnect`] over joint angles, with the whole
//! arm's clearance ([`ArmModel`]) as its configuration space ([`ArmSpace`]).
//!
//! Beyond the paper (docs/PAPER.md §5 plans the tool point only). `run::plan` takes this route
//! where no tool-space plan verifies: the elbow may change branch, and any chain (the paper's
//! arm or a custom one) can use it, since it needs IK at the two ends only. Where the task
//! holds the tool, [`plan_held_joint_space`] searches first among the configurations that keep
//! its orientation ([`ArmSpace::held`]: the paper's arm's pitch and yaw couplings, one joint
//! each following the others), so the rest-to-rest motion along the path holds the tool as
//! the tool-space routes do; [`plan_joint_space`] lets the tool tilt between the ends.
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

/// Most pairs of end configurations (start branch, goal branch) tried, the caller's best
/// ranked first (the pipeline's: the fastest rest-to-rest bound).
pub const MAX_END_PAIRS: usize = 4;

/// The whole arm's configuration space in scaled coordinates `u_k = s_k q_k` (m) of its free
/// joints, with `s_k = max(r_k, MIN_JOINT_SCALE)` and `r_k` the chain's axis radii, so that
/// the search's Euclidean metric, its step and its shortcuts weigh each joint by how far it
/// moves the arm: the chain's joint limits (widened by [`dh_kin::LIMIT_TOLERANCE`], as every
/// limit check allows), scaled; the worst whole-arm reading as the clearance; the travel
/// bound `sum_j r_j |dq_j|` (module docs).
///
/// [`ArmSpace::new`] frees every joint. [`ArmSpace::held`] searches the affine set of
/// configurations that keep linear couplings (the tool's orientation held,
/// [`crate::clearance_oracle::tool_couplings`]): one joint per coupling follows the others
/// (`q = offset + M q_free`), so every straight edge of the search, and so the rest-to-rest
/// motion along it, keeps the couplings (up to rounding, ~1e-16 rad); a configuration whose dependent joints
/// leave their limits reads as `-inf` (the limits are convex, so an edge between two
/// configurations within them stays within them).
#[derive(Debug, Clone)]
pub struct ArmSpace<'a> {
    model: &'a ArmModel<'a>,
    bounds: Vec<(f64, f64)>,
    radii: Vec<f64>,
    /// The free joints' indices.
    free: Vec<usize>,
    /// The free joints' scales `s_k` (m per rad).
    scale: Vec<f64>,
    /// Per joint `j`: `q_j = offset[j] + sum_k map[j][k] q_free[k]`.
    offset: Vec<f64>,
    map: Vec<Vec<f64>>,
    /// The dependent joints with their (widened) limits (rad), checked by the clearance.
    dependent: Vec<(usize, f64, f64)>,
}

/// Smallest |pivot| of the elimination in [`ArmSpace::held`] (relative to the coupling's
/// largest coefficient): below it the couplings are taken as dependent.
const PIVOT_TOLERANCE: f64 = 1e-9;

impl<'a> ArmSpace<'a> {
    /// The space of `model`'s chain, every joint free.
    #[must_use]
    pub fn new(model: &'a ArmModel<'a>) -> Self {
        let n = model.chain().joints().len();
        let map = (0..n)
            .map(|j| (0..n).map(|k| if j == k { 1.0 } else { 0.0 }).collect())
            .collect();
        Self::with_map(model, (0..n).collect(), vec![0.0; n], map)
    }

    /// The space of `model`'s chain restricted to the configurations that keep `couplings`
    /// (`Σ c_j q_j = offset` each): Gauss-Jordan elimination makes one joint per coupling
    /// dependent (the last with the largest coefficient in its row). `None` when a
    /// coupling has another number of joints, or the couplings are dependent or
    /// inconsistent.
    #[must_use]
    pub fn held(model: &'a ArmModel<'a>, couplings: &[quintic::LinearCoupling]) -> Option<Self> {
        let n = model.chain().joints().len();
        // Rows [c | offset], reduced so that each pivot column is a unit column.
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(couplings.len());
        for c in couplings {
            if c.coefficients.len() != n {
                return None;
            }
            let mut row = c.coefficients.clone();
            row.push(c.offset);
            rows.push(row);
        }
        let given: Vec<f64> = rows
            .iter()
            .map(|row| row[..n].iter().fold(0.0_f64, |m, x| m.max(x.abs())))
            .collect();
        let mut pivots: Vec<usize> = Vec::with_capacity(rows.len());
        for r in 0..rows.len() {
            // The other pivots' columns are zero in this row by now.
            let largest = rows[r][..n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            if largest.is_nan() || largest <= PIVOT_TOLERANCE * given[r] {
                return None;
            }
            let p = (0..n).rev().find(|&j| rows[r][j].abs() >= largest)?;
            let pivot = rows[r][p];
            rows[r].iter_mut().for_each(|x| *x /= pivot);
            rows[r][p] = 1.0;
            for o in 0..rows.len() {
                if o != r && rows[o][p] != 0.0 {
                    let f = rows[o][p];
                    let pivot_row = rows[r].clone();
                    rows[o]
                        .iter_mut()
                        .zip(&pivot_row)
                        .for_each(|(x, y)| *x -= f * y);
                    rows[o][p] = 0.0;
                }
            }
            pivots.push(p);
        }
        let free: Vec<usize> = (0..n).filter(|j| !pivots.contains(j)).collect();
        let mut offset = vec![0.0; n];
        let mut map = vec![vec![0.0; free.len()]; n];
        for (k, &j) in free.iter().enumerate() {
            map[j][k] = 1.0;
        }
        // Row r: q_p + sum_{free} row[k] q_k = offset (the other pivots' columns are 0).
        for (row, &p) in rows.iter().zip(&pivots) {
            offset[p] = row[n];
            for (k, &j) in free.iter().enumerate() {
                map[p][k] = -row[j];
            }
        }
        if offset
            .iter()
            .chain(map.iter().flatten())
            .any(|x| !x.is_finite())
        {
            return None;
        }
        Some(Self::with_map(model, free, offset, map))
    }

    fn with_map(
        model: &'a ArmModel<'a>,
        free: Vec<usize>,
        offset: Vec<f64>,
        map: Vec<Vec<f64>>,
    ) -> Self {
        let chain = model.chain();
        let radii = chain.axis_radii();
        let joints = chain.joints();
        let scale: Vec<f64> = free
            .iter()
            .map(|&j| radii[j].max(MIN_JOINT_SCALE))
            .collect();
        let bounds = free
            .iter()
            .zip(&scale)
            .map(|(&j, s)| {
                (
                    s * (joints[j].min - dh_kin::LIMIT_TOLERANCE),
                    s * (joints[j].max + dh_kin::LIMIT_TOLERANCE),
                )
            })
            .collect();
        let dependent = (0..joints.len())
            .filter(|j| !free.contains(j))
            .map(|j| {
                (
                    j,
                    joints[j].min - dh_kin::LIMIT_TOLERANCE,
                    joints[j].max + dh_kin::LIMIT_TOLERANCE,
                )
            })
            .collect();
        Self {
            model,
            bounds,
            radii,
            free,
            scale,
            offset,
            map,
            dependent,
        }
    }

    /// The scaled coordinates (m) of joint angles `q` (rad; in a held space, a configuration
    /// that keeps the couplings).
    #[must_use]
    pub fn to_coordinates(&self, q: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .zip(&self.scale)
            .map(|(&j, s)| q[j] * s)
            .collect()
    }

    /// The joint angles (rad) of scaled coordinates `u` (m).
    #[must_use]
    pub fn to_angles(&self, u: &[f64]) -> Vec<f64> {
        if self.dependent.is_empty() {
            // Every joint free (the map is the identity): as before the held spaces.
            return u.iter().zip(&self.scale).map(|(u, s)| u / s).collect();
        }
        self.offset
            .iter()
            .zip(&self.map)
            .map(|(o, row)| {
                o + row
                    .iter()
                    .zip(u.iter().zip(&self.scale))
                    .map(|(m, (u, s))| m * u / s)
                    .sum::<f64>()
            })
            .collect()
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
        let q = self.to_angles(u);
        if self
            .dependent
            .iter()
            .any(|&(j, min, max)| !(min..=max).contains(&q[j]))
        {
            return f64::NEG_INFINITY;
        }
        match self.model.check(&q) {
            Ok(c) => c
                .worst(self.model.clearance())
                .map_or(f64::INFINITY, |(shortfall, _)| shortfall),
            Err(_) => f64::NEG_INFINITY,
        }
    }

    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        if self.dependent.is_empty() {
            return self
                .radii
                .iter()
                .zip(&self.scale)
                .zip(a.iter().zip(b))
                .map(|((r, s), (x, y))| r / s * (y - x).abs())
                .sum();
        }
        let du: Vec<f64> = a
            .iter()
            .zip(b)
            .zip(&self.scale)
            .map(|((x, y), s)| (y - x) / s)
            .collect();
        self.radii
            .iter()
            .zip(&self.map)
            .map(|(r, row)| r * row.iter().zip(&du).map(|(m, d)| m * d).sum::<f64>().abs())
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
    /// Wall-clock time of all the runs tried, s.
    pub planning_time_s: f64,
}

/// Plans a whole-arm motion in joint space from one of `starts` to one of `goals` (end
/// configurations, rad; the caller's IK solutions): the pairs in increasing `rank` (the
/// pipeline's: their rest-to-rest time bound; nearest in the arm's metric on a tie), at most
/// [`MAX_END_PAIRS`], each with [`RrtConnect`] ([`JOINT_STEP`], [`JOINT_MAX_ITERATIONS`],
/// [`JOINT_MAX_DEPTH`], greedy and then [`JOINT_SMOOTHING_ROUNDS`] random certified
/// shortcuts; margin [`JOINT_MARGIN`] or half the ends' clearance, beyond the requirement the
/// clearance holds), seeded from `seed` (the pair's rank added). The iteration and smoothing
/// budgets stop each run (deterministic); `time_budget_s` (s) is only the wall-clock safety
/// net, shared by the pairs' runs (each gets what the earlier ones left). Returns the first
/// run that reaches its goal, whether the clock stopped any run, and their time.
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
    rank: &dyn Fn(&[f64], &[f64]) -> f64,
) -> Result<JointSearch, PlanError> {
    let pairs: Vec<(&ArmSpace<'_>, &Vec<f64>, &Vec<f64>)> = starts
        .iter()
        .flat_map(|s| goals.iter().map(move |g| (space, s, g)))
        .collect();
    plan_pairs(space, pairs, seed, time_budget_s, rank)
}

/// Largest |coupling residual| (rad) of a goal configuration for [`plan_held_joint_space`] to
/// pair it with a start (the held space's couplings come from the start).
pub const HELD_TOLERANCE: f64 = 1e-9;

/// [`plan_joint_space`] within the configurations that keep linear couplings (the tool's
/// orientation held): `couplings_of(start)` gives each start configuration's couplings
/// (`None`: that start has none), the search runs in [`ArmSpace::held`] of them, and a start
/// pairs only with the goals that keep its couplings within [`HELD_TOLERANCE`] (a goal
/// whose wrist angle differs by a turn does not). Every edge of the path, so the
/// rest-to-rest motion along it, keeps the couplings.
///
/// # Errors
/// As [`plan_joint_space`].
pub fn plan_held_joint_space(
    model: &ArmModel<'_>,
    couplings_of: &dyn Fn(&[f64]) -> Option<Vec<quintic::LinearCoupling>>,
    starts: &[Vec<f64>],
    goals: &[Vec<f64>],
    seed: u64,
    time_budget_s: f64,
    rank: &dyn Fn(&[f64], &[f64]) -> f64,
) -> Result<JointSearch, PlanError> {
    let held: Vec<Option<(Vec<quintic::LinearCoupling>, ArmSpace<'_>)>> = starts
        .iter()
        .map(|s| couplings_of(s).and_then(|c| ArmSpace::held(model, &c).map(|h| (c, h))))
        .collect();
    let mut pairs = Vec::new();
    for (s, held) in starts.iter().zip(&held) {
        let Some((couplings, space)) = held else {
            continue;
        };
        let keeps = |g: &&Vec<f64>| {
            couplings
                .iter()
                .all(|c| c.residual(g).abs() <= HELD_TOLERANCE)
        };
        for g in goals.iter().filter(keeps) {
            pairs.push((space, s, g));
        }
    }
    let free = ArmSpace::new(model);
    plan_pairs(&free, pairs, seed, time_budget_s, rank)
}

/// The loop of [`plan_joint_space`] over `(space, start, goal)` pairs (rad): lowest `rank`
/// first (nearest in `metric`'s coordinates on a tie), at most [`MAX_END_PAIRS`], the first
/// that reaches its goal.
fn plan_pairs(
    metric: &ArmSpace<'_>,
    mut pairs: Vec<(&ArmSpace<'_>, &Vec<f64>, &Vec<f64>)>,
    seed: u64,
    time_budget_s: f64,
    rank: &dyn Fn(&[f64], &[f64]) -> f64,
) -> Result<JointSearch, PlanError> {
    let gap = |s: &[f64], g: &[f64]| distance(&metric.to_coordinates(s), &metric.to_coordinates(g));
    // The caller's rank first, the distance in `metric` on a tie; stable: equal keys keep
    // the order of starts, then goals.
    pairs.sort_by(|a, b| {
        rank(a.1, a.2)
            .total_cmp(&rank(b.1, b.2))
            .then_with(|| gap(a.1, a.2).total_cmp(&gap(b.1, b.2)))
    });
    let mut time_limited = false;
    let mut spent = 0.0;
    for (rank, (space, start, goal)) in pairs.into_iter().take(MAX_END_PAIRS).enumerate() {
        let (start, goal) = (space.to_coordinates(start), space.to_coordinates(goal));
        let ends = space.clearance(&start).min(space.clearance(&goal));
        let margin = if ends >= 0.0 {
            JOINT_MARGIN.min(0.5 * ends)
        } else {
            0.0
        };
        let planner = RrtConnect::new(RrtConnectOptions {
            seed: seed.wrapping_add(rank as u64),
            max_iterations: JOINT_MAX_ITERATIONS,
            time_budget_s: (time_budget_s - spent).max(0.0),
            step: JOINT_STEP,
            margin,
            max_depth: JOINT_MAX_DEPTH,
            shortcut: true,
            smoothing_rounds: JOINT_SMOOTHING_ROUNDS,
        })?;
        let mut plan = planner.plan(space, &start, &goal)?;
        time_limited |= plan.stats.time_limited;
        spent += plan.stats.planning_time_s;
        if plan.status.is_reached() {
            plan.path = plan.path.iter().map(|u| space.to_angles(u)).collect();
            return Ok(JointSearch {
                plan: Some(plan),
                time_limited,
                planning_time_s: spent,
            });
        }
    }
    Ok(JointSearch {
        plan: None,
        time_limited,
        planning_time_s: spent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use apf_plan::{Cylinder, DistanceField};
    use glam::DVec3;
    use quintic::LinearCoupling;

    /// The paper's arm's tool couplings through `q`: pitch `q2 + q3 + q4`, yaw `q5 - q1`.
    fn couplings(q: &[f64]) -> Vec<LinearCoupling> {
        [[0.0, 1.0, 1.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0, 1.0]]
            .iter()
            .map(|c| {
                let offset = c.iter().zip(q).map(|(a, x)| a * x).sum();
                LinearCoupling::new(c.to_vec(), offset).unwrap()
            })
            .collect()
    }

    #[test]
    fn a_held_space_keeps_the_couplings_and_bounds_the_travel_of_the_full_angles() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.20), 0.01, 0.40).unwrap();
        let fields: Vec<&dyn DistanceField> = vec![&pole];
        let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.002).unwrap();
        let start = [0.1, 0.6, -1.1, 0.5 - 0.6 + 1.1, 0.3];
        let cs = couplings(&start);
        let held = ArmSpace::held(&model, &cs).expect("independent couplings");
        assert_eq!(held.dim(), 3);
        // The start round-trips; random coordinates give configurations that keep both
        // couplings, whose travel bound is sum_j r_j |dq_j| over all five joints.
        let back = held.to_angles(&held.to_coordinates(&start));
        for (a, b) in back.iter().zip(&start) {
            assert!((a - b).abs() <= 1e-12, "{back:?} vs {start:?}");
        }
        let radii = robot.chain().axis_radii();
        let mut x = 0.37_f64;
        let mut next = || {
            x = (x * 997.0 + 0.123).fract();
            x - 0.5
        };
        for _ in 0..50 {
            let a: Vec<f64> = (0..3).map(|_| 0.3 * next()).collect();
            let b: Vec<f64> = (0..3).map(|_| 0.3 * next()).collect();
            let (qa, qb) = (held.to_angles(&a), held.to_angles(&b));
            for c in &cs {
                assert!(c.residual(&qa).abs() <= 1e-12, "{}", c.residual(&qa));
            }
            let travel: f64 = radii
                .iter()
                .zip(qa.iter().zip(&qb))
                .map(|(r, (p, q))| r * (q - p).abs())
                .sum();
            let bound = held.travel_bound(&a, &b);
            assert!(
                (bound - travel).abs() <= 1e-12 * (1.0 + travel),
                "{bound} vs {travel}"
            );
        }
        // The free space's bound is the same sum.
        let free = ArmSpace::new(&model);
        assert_eq!(free.dim(), 5);
        let (qa, qb): ([f64; 5], [f64; 5]) =
            ([0.1, 0.2, -0.3, 0.4, 0.5], [0.0, 0.5, -0.9, 0.1, -0.2]);
        let travel: f64 = radii
            .iter()
            .zip(qa.iter().zip(&qb))
            .map(|(r, (p, q))| r * (q - p).abs())
            .sum();
        let bound = free.travel_bound(&free.to_coordinates(&qa), &free.to_coordinates(&qb));
        assert!((bound - travel).abs() <= 1e-12, "{bound} vs {travel}");
        // A dependent joint pushed past its limit reads as -inf; the free joints stay in
        // the search's box.
        let wrist = robot.chain().joints()[3];
        let mut far = start;
        far[1] = 0.0;
        far[2] = 0.0;
        far[3] = wrist.max + 0.5;
        let far_cs = couplings(&far);
        let held_far = ArmSpace::held(&model, &far_cs).expect("independent");
        let reading = held_far.clearance(&held_far.to_coordinates(&far));
        assert!(reading.is_infinite() && reading < 0.0, "{reading}");
    }

    #[test]
    fn dependent_inconsistent_or_misshapen_couplings_give_no_held_space() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let fields: Vec<&dyn DistanceField> = Vec::new();
        let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.002).unwrap();
        let q = [0.1, 0.6, -1.1, 0.5, 0.3];
        let mut twice = couplings(&q);
        twice.push(twice[0].clone());
        assert!(ArmSpace::held(&model, &twice).is_none());
        let mut shifted = twice.clone();
        shifted[2].offset += 1.0;
        assert!(ArmSpace::held(&model, &shifted).is_none());
        // Nearly dependent (a pivot of 1e-12 against coefficients of 1): the elimination
        // would make a joint follow the others with factors of 1e12; none.
        let mut nearly = twice.clone();
        nearly[2].coefficients[0] += 1e-12;
        assert!(ArmSpace::held(&model, &nearly).is_none());
        let short = vec![LinearCoupling::new(vec![1.0, 1.0], 0.0).unwrap()];
        assert!(ArmSpace::held(&model, &short).is_none());
        // No couplings: every joint free, the same coordinates as the free space.
        let none = ArmSpace::held(&model, &[]).expect("nothing to eliminate");
        let free = ArmSpace::new(&model);
        assert_eq!(none.to_coordinates(&q), free.to_coordinates(&q));
        assert_eq!(none.dim(), 5);
    }
}
