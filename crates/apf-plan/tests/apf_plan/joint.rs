//! Conformance of the joint-space planner (RRT-Connect over a caller's `ConfigSpace`):
//! a 2-D point among discs and boxes, a 5-link planar arm, infeasible ends, a narrow
//! passage, determinism, no path at all. Every returned edge is re-checked independently
//! at fine spacing.

use apf_plan::{
    ConfigSpace, JointPlan, JointStatus, PlanError, RrtConnect, RrtConnectOptions,
    certify_joint_edge,
};

/// Spacing of the test's own re-check along every edge, configuration units: a hundredth
/// of the default step.
const RECHECK_SPACING: f64 = 1e-3;

/// A point in the unit square among discs `(x, y, r)` and boxes `(x0, y0, x1, y1)`.
struct Plane {
    bounds: Vec<(f64, f64)>,
    discs: Vec<[f64; 3]>,
    boxes: Vec<[f64; 4]>,
}

impl Plane {
    fn new(discs: Vec<[f64; 3]>, boxes: Vec<[f64; 4]>) -> Self {
        Self {
            bounds: vec![(0.0, 1.0); 2],
            discs,
            boxes,
        }
    }
}

fn box_distance(b: &[f64; 4], x: f64, y: f64) -> f64 {
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let (hx, hy) = (0.5 * (b[2] - b[0]), 0.5 * (b[3] - b[1]));
    let (qx, qy) = ((x - cx).abs() - hx, (y - cy).abs() - hy);
    qx.max(0.0).hypot(qy.max(0.0)) + qx.max(qy).min(0.0)
}

impl ConfigSpace for Plane {
    fn dim(&self) -> usize {
        2
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn clearance(&self, q: &[f64]) -> f64 {
        let d = self
            .discs
            .iter()
            .map(|c| (q[0] - c[0]).hypot(q[1] - c[1]) - c[2]);
        let b = self.boxes.iter().map(|b| box_distance(b, q[0], q[1]));
        d.chain(b).fold(f64::INFINITY, f64::min)
    }
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
}

/// A planar arm of five links from the origin among discs; joint angles relative.
struct Arm {
    lengths: [f64; 5],
    bounds: Vec<(f64, f64)>,
    discs: Vec<[f64; 3]>,
}

impl Arm {
    fn new(discs: Vec<[f64; 3]>) -> Self {
        Self {
            lengths: [0.3, 0.25, 0.2, 0.15, 0.1],
            bounds: vec![(-std::f64::consts::PI, std::f64::consts::PI); 5],
            discs,
        }
    }
    fn joints(&self, q: &[f64]) -> [[f64; 2]; 6] {
        let mut out = [[0.0; 2]; 6];
        let mut angle = 0.0;
        for i in 0..5 {
            angle += q[i];
            out[i + 1] = [
                out[i][0] + self.lengths[i] * angle.cos(),
                out[i][1] + self.lengths[i] * angle.sin(),
            ];
        }
        out
    }
}

fn segment_point_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let len2 = abx * abx + aby * aby;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * abx).hypot(p[1] - a[1] - t * aby)
}

impl ConfigSpace for Arm {
    fn dim(&self) -> usize {
        5
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn clearance(&self, q: &[f64]) -> f64 {
        let j = self.joints(q);
        let mut best = f64::INFINITY;
        for w in j.windows(2) {
            for c in &self.discs {
                best = best.min(segment_point_distance(w[0], w[1], [c[0], c[1]]) - c[2]);
            }
        }
        best
    }
    /// A change of joint i moves every point beyond it along an arc of radius at most the
    /// summed length of the links after joint i.
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..5)
            .map(|i| (b[i] - a[i]).abs() * self.lengths[i..].iter().sum::<f64>())
            .sum()
    }
}

/// Re-checks every edge of `plan` at [`RECHECK_SPACING`]: the clearance stays at least
/// `margin`; the path runs from `start`, to `goal` when reached.
fn recheck(space: &dyn ConfigSpace, plan: &JointPlan, start: &[f64], goal: &[f64], margin: f64) {
    assert_eq!(plan.path.first().map(Vec::as_slice), Some(start));
    if plan.status.is_reached() {
        assert_eq!(plan.path.last().map(Vec::as_slice), Some(goal));
    }
    let mut sampled_min = f64::INFINITY;
    for (k, w) in plan.path.windows(2).enumerate() {
        let len: f64 = w[0]
            .iter()
            .zip(&w[1])
            .map(|(a, b)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt();
        let n = (len / RECHECK_SPACING).ceil().max(1.0) as usize;
        for s in 0..=n {
            let t = s as f64 / n as f64;
            let q: Vec<f64> = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| a + (b - a) * t)
                .collect();
            for (i, (&v, &(lo, hi))) in q.iter().zip(space.bounds()).enumerate() {
                assert!(
                    lo <= v && v <= hi,
                    "edge {k}: coordinate {i} = {v} out of bounds"
                );
            }
            let c = space.clearance(&q);
            assert!(
                c >= margin,
                "edge {k} at t = {t}: clearance {c} < margin {margin}"
            );
            sampled_min = sampled_min.min(c);
        }
    }
    assert!(plan.stats.min_clearance >= margin);
    assert!(plan.stats.min_clearance <= sampled_min);
}

fn planner(seed: u64, margin: f64) -> RrtConnect {
    RrtConnect::new(RrtConnectOptions {
        seed,
        margin,
        step: 0.05,
        ..RrtConnectOptions::default()
    })
    .unwrap()
}

/// Discs between the start (lower left) and the goal (upper right).
fn disc_field() -> Plane {
    Plane::new(
        vec![
            [0.5, 0.5, 0.2],
            [0.25, 0.7, 0.12],
            [0.75, 0.3, 0.12],
            [0.8, 0.75, 0.08],
        ],
        Vec::new(),
    )
}

#[test]
fn two_d_discs_every_edge_keeps_the_margin() {
    let space = disc_field();
    let (start, goal) = ([0.1, 0.1], [0.95, 0.95]);
    for seed in 0..8 {
        let plan = planner(seed, 0.01).plan(&space, &start, &goal).unwrap();
        assert_eq!(plan.status, JointStatus::Reached, "seed {seed}");
        // The straight line crosses the big disc: the path must bend.
        assert!(plan.path.len() >= 3, "seed {seed}: {:?}", plan.path);
        recheck(&space, &plan, &start, &goal, 0.01);
        // Shortcutting leaves a short path: well under twice the straight distance.
        assert!(plan.stats.length < 2.0 * 0.85 * 2f64.sqrt());
    }
}

#[test]
fn five_link_arm_swings_past_discs() {
    // The arm starts stretched along +x and must end stretched along +y, with discs in
    // the way of the direct sweep and near the base.
    let space = Arm::new(vec![
        [0.55, 0.55, 0.12],
        [0.2, 0.35, 0.06],
        [-0.6, 0.3, 0.1],
    ]);
    let start = [0.0, 0.0, 0.0, 0.0, 0.0];
    let goal = [std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0];
    assert!(
        !certify_joint_edge(
            &space,
            &start,
            &goal,
            (space.clearance(&start), space.clearance(&goal)),
            0.0,
            0.05,
            12
        )
        .clear
    );
    let opts = RrtConnectOptions {
        seed: 4,
        step: 0.1,
        margin: 0.005,
        ..RrtConnectOptions::default()
    };
    let plan = RrtConnect::new(opts)
        .unwrap()
        .plan(&space, &start, &goal)
        .unwrap();
    assert_eq!(plan.status, JointStatus::Reached);
    recheck(&space, &plan, &start, &goal, 0.005);
}

#[test]
fn start_or_goal_in_collision_is_a_status() {
    let space = disc_field();
    let p = planner(0, 0.01);
    let plan = p.plan(&space, &[0.5, 0.5], &[0.9, 0.9]).unwrap();
    assert!(
        matches!(plan.status, JointStatus::StartInCollision { clearance } if (clearance + 0.2).abs() < 1e-12)
    );
    assert!(plan.path.is_empty());
    // 5 mm from a disc: free at margin 0, not at margin 1 cm.
    let plan = p.plan(&space, &[0.1, 0.1], &[0.5, 0.705]).unwrap();
    assert!(matches!(plan.status, JointStatus::GoalInCollision { .. }));
    let ok = planner(0, 0.0)
        .plan(&space, &[0.1, 0.1], &[0.5, 0.705])
        .unwrap();
    assert!(ok.status.is_reached());
}

#[test]
fn narrow_passage_is_found() {
    // A wall across x = 0.5 with a 6 cm gap at y = 0.5; with a 2 cm margin 2 cm remain.
    let space = Plane::new(
        Vec::new(),
        vec![[0.48, 0.0, 0.52, 0.47], [0.48, 0.53, 0.52, 1.0]],
    );
    let (start, goal) = ([0.1, 0.1], [0.9, 0.9]);
    let opts = RrtConnectOptions {
        seed: 11,
        step: 0.02,
        margin: 0.02,
        max_iterations: 20_000,
        ..RrtConnectOptions::default()
    };
    let plan = RrtConnect::new(opts)
        .unwrap()
        .plan(&space, &start, &goal)
        .unwrap();
    assert_eq!(plan.status, JointStatus::Reached);
    recheck(&space, &plan, &start, &goal, 0.02);
    // The path goes through the gap.
    let crosses = plan.path.windows(2).any(|w| {
        let (a, b) = (&w[0], &w[1]);
        (a[0] - 0.5) * (b[0] - 0.5) <= 0.0 && {
            let t = (0.5 - a[0]) / (b[0] - a[0]);
            (a[1] + t * (b[1] - a[1]) - 0.5).abs() < 0.03
        }
    });
    assert!(crosses, "{:?}", plan.path);
}

#[test]
fn same_seed_same_path() {
    let space = disc_field();
    let (start, goal) = ([0.1, 0.1], [0.95, 0.95]);
    let a = planner(42, 0.01).plan(&space, &start, &goal).unwrap();
    let b = planner(42, 0.01).plan(&space, &start, &goal).unwrap();
    assert_eq!(a.path, b.path);
    assert_eq!(a.stats.iterations, b.stats.iterations);
    let c = planner(43, 0.01).plan(&space, &start, &goal).unwrap();
    assert!(c.status.is_reached());
}

#[test]
fn no_path_spends_the_budget_and_returns() {
    // The goal is boxed in by four walls.
    let space = Plane::new(
        Vec::new(),
        vec![
            [0.6, 0.6, 0.9, 0.65],
            [0.6, 0.85, 0.9, 0.9],
            [0.6, 0.6, 0.65, 0.9],
            [0.85, 0.6, 0.9, 0.9],
        ],
    );
    let (start, goal) = ([0.1, 0.1], [0.75, 0.75]);
    let opts = RrtConnectOptions {
        max_iterations: 600,
        ..RrtConnectOptions::default()
    };
    let plan = RrtConnect::new(opts)
        .unwrap()
        .plan(&space, &start, &goal)
        .unwrap();
    let JointStatus::IterationBudgetSpent { gap } = plan.status else {
        panic!("{:?}", plan.status)
    };
    assert!(
        gap >= 0.1 - 1e-12,
        "the walls keep the tree 10 cm from the goal: {gap}"
    );
    assert_eq!(plan.stats.iterations, 600);
    recheck(&space, &plan, &start, &goal, 0.0);
    // A zero time budget stops at once, with the start alone.
    let opts = RrtConnectOptions {
        time_budget_s: 0.0,
        ..RrtConnectOptions::default()
    };
    let plan = RrtConnect::new(opts)
        .unwrap()
        .plan(&space, &start, &goal)
        .unwrap();
    assert!(matches!(plan.status, JointStatus::TimeBudgetSpent { .. }));
    assert_eq!(plan.path, vec![start.to_vec()]);
}

#[test]
fn bad_input_is_an_error() {
    let space = disc_field();
    let p = planner(0, 0.0);
    assert!(matches!(
        p.plan(&space, &[0.1], &[0.9, 0.9]),
        Err(PlanError::DimensionMismatch {
            what: "start",
            len: 1,
            dim: 2
        })
    ));
    assert!(matches!(
        p.plan(&space, &[0.1, 0.1], &[0.9, 1.5]),
        Err(PlanError::JointOutOfBounds {
            what: "goal",
            joint: 1,
            ..
        })
    ));
    assert!(matches!(
        p.plan(&space, &[f64::NAN, 0.1], &[0.9, 0.9]),
        Err(PlanError::NonFinite { field: "start", .. })
    ));
    let mut bad = disc_field();
    bad.bounds[0] = (1.0, 0.0);
    assert!(matches!(
        p.plan(&bad, &[0.1, 0.1], &[0.9, 0.9]),
        Err(PlanError::InvalidJointBounds { joint: 0, .. })
    ));
    let tiny = RrtConnect::new(RrtConnectOptions {
        step: 1e-9,
        ..RrtConnectOptions::default()
    })
    .unwrap();
    assert!(matches!(
        tiny.plan(&space, &[0.1, 0.1], &[0.9, 0.9]),
        Err(PlanError::BelowMinimum { field: "step", .. })
    ));
    for (step, margin, budget) in [(0.0, 0.0, 1.0), (0.1, -1.0, 1.0), (0.1, 0.0, f64::NAN)] {
        assert!(
            RrtConnect::new(RrtConnectOptions {
                step,
                margin,
                time_budget_s: budget,
                ..RrtConnectOptions::default()
            })
            .is_err()
        );
    }
    let msg = PlanError::DimensionMismatch {
        what: "start",
        len: 1,
        dim: 2,
    }
    .to_string();
    assert!(
        msg.contains("start") && msg.contains('1') && msg.contains('2'),
        "{msg}"
    );
}

#[test]
fn smoothing_rounds_shorten_the_path_keep_every_edge_clear_and_are_deterministic() {
    let space = disc_field();
    let (start, goal) = ([0.1, 0.1], [0.95, 0.95]);
    let mut shorter = 0;
    for seed in 0..8 {
        let plain = planner(seed, 0.01).plan(&space, &start, &goal).unwrap();
        let smoothed = |rounds| {
            RrtConnect::new(RrtConnectOptions {
                seed,
                margin: 0.01,
                step: 0.05,
                smoothing_rounds: rounds,
                ..RrtConnectOptions::default()
            })
            .unwrap()
            .plan(&space, &start, &goal)
            .unwrap()
        };
        let plan = smoothed(200);
        assert_eq!(plan.status, JointStatus::Reached, "seed {seed}");
        recheck(&space, &plan, &start, &goal, 0.01);
        // The test's own length: never longer than the greedy shortcut alone.
        let length: f64 = plan
            .path
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        assert!((length - plan.stats.length).abs() < 1e-12);
        assert!(length <= plain.stats.length + 1e-12, "seed {seed}");
        shorter += usize::from(length < plain.stats.length - 1e-6);
        assert_eq!(
            plan.path,
            smoothed(200).path,
            "seed {seed}: not deterministic"
        );
    }
    assert!(shorter >= 4, "smoothing shortened {shorter} of 8 paths");
}
