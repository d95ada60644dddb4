//! Results independent of the machine's speed: the deterministic budgets (steps, iterations,
//! smoothing rounds) end every search, so the same problem gives the same path bit for bit
//! whatever the wall-clock safety net (`time_budget_s`) and whatever else the machine is
//! doing; a run the clock does stop says so (`time_limited`).

use std::sync::atomic::{AtomicBool, Ordering};

use apf_plan::{
    Apf, ApfOptions, ConfigSpace, Cylinder, DistanceField, JointPlan, JointStatus, Mode, Plan,
    Planner, Problem, RrtConnect, RrtConnectOptions, RrtStar, RrtStarOptions, Sphere, Status,
};
use glam::DVec3;

use crate::conformance::recheck;

/// Wall-clock budgets that no run here comes near (s): infinite (the leaf crates' default),
/// the pipeline's largest `planner.time_limit`, and a large finite one.
const UNREACHED_BUDGETS_S: [f64; 3] = [f64::INFINITY, 3600.0, 1e6];

/// RRT* iterations of the runs compared: enough to find and refine a path round the poles.
const RRT_ITERATIONS: usize = 1500;

/// The path's coordinates as bits: equality means the same path, not a close one.
fn bits(path: &[DVec3]) -> Vec<u64> {
    path.iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

fn joint_bits(path: &[Vec<f64>]) -> Vec<u64> {
    path.iter().flatten().map(|x| x.to_bits()).collect()
}

/// Runs `f` while a second thread spins on the CPU (the machine made busier); the spinning
/// stops when `f` returns.
fn with_busy_thread<T>(f: impl FnOnce() -> T) -> T {
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            let mut x = 0u64;
            while !stop.load(Ordering::Relaxed) {
                x = std::hint::black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
            }
        });
        let out = f();
        stop.store(true, Ordering::Relaxed);
        out
    })
}

fn poles() -> (Cylinder, Sphere) {
    (
        Cylinder::new(DVec3::new(0.52, 0.08, 0.1), 0.015, 0.3).unwrap(),
        Sphere::new(DVec3::new(0.49, 0.14, 0.12), 0.02).unwrap(),
    )
}

const START: DVec3 = DVec3::new(0.59, 0.0, 0.12);
const GOAL: DVec3 = DVec3::new(0.45, 0.2, 0.12);

fn rrt_star(budget_s: f64) -> RrtStar {
    RrtStar::new(RrtStarOptions {
        seed: 7,
        max_iterations: RRT_ITERATIONS,
        time_budget_s: budget_s,
        steer: 0.03,
        ..RrtStarOptions::default()
    })
    .unwrap()
}

fn same_plan(a: &Plan, b: &Plan, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(bits(&a.path), bits(&b.path), "{what}: paths differ");
    assert_eq!(a.stats.steps, b.stats.steps, "{what}");
    assert_eq!(a.stats.tree_nodes, b.stats.tree_nodes, "{what}");
}

#[test]
fn rrt_star_path_is_the_same_for_any_unreached_time_limit_and_under_load() {
    let (c, s) = poles();
    let obs: [&dyn DistanceField; 2] = [&c, &s];
    let problem = Problem::new(START, GOAL, &obs)
        .with_clearance(0.005)
        .unwrap();
    let reference = rrt_star(f64::INFINITY).plan(&problem).unwrap();
    assert!(reference.status.is_reached(), "{:?}", reference.status);
    assert_eq!(
        reference.stats.steps, RRT_ITERATIONS,
        "the iteration budget ends it"
    );
    assert!(!reference.stats.time_limited);
    recheck(&reference.path, &obs, 0.005);
    // The straight line is blocked: a detour, not the trivial path.
    assert!(reference.path.len() > 2, "{:?}", reference.path);
    for budget in UNREACHED_BUDGETS_S {
        let plan = rrt_star(budget).plan(&problem).unwrap();
        same_plan(&reference, &plan, &format!("time budget {budget} s"));
        assert!(!plan.stats.time_limited);
    }
    let busy = with_busy_thread(|| rrt_star(3600.0).plan(&problem).unwrap());
    same_plan(&reference, &busy, "with a busy second thread");
    assert!(!busy.stats.time_limited);
}

/// The unit square with a wall across it, open at the top: a point's clearance.
struct Wall;

const WALL_BOUNDS: [(f64, f64); 2] = [(0.0, 1.0); 2];

impl ConfigSpace for Wall {
    fn dim(&self) -> usize {
        2
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &WALL_BOUNDS
    }
    fn clearance(&self, q: &[f64]) -> f64 {
        // The box x in [0.45, 0.55], y in [0, 0.8].
        let (qx, qy) = ((q[0] - 0.5).abs() - 0.05, (q[1] - 0.4).abs() - 0.4);
        qx.max(0.0).hypot(qy.max(0.0)) + qx.max(qy).min(0.0)
    }
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
}

fn rrt_connect(budget_s: f64) -> RrtConnect {
    RrtConnect::new(RrtConnectOptions {
        seed: 3,
        time_budget_s: budget_s,
        step: 0.05,
        margin: 0.01,
        smoothing_rounds: 50,
        ..RrtConnectOptions::default()
    })
    .unwrap()
}

fn same_joint_plan(a: &JointPlan, b: &JointPlan, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(
        joint_bits(&a.path),
        joint_bits(&b.path),
        "{what}: paths differ"
    );
    assert_eq!(a.stats.iterations, b.stats.iterations, "{what}");
    assert_eq!(a.stats.start_tree_nodes, b.stats.start_tree_nodes, "{what}");
    assert_eq!(a.stats.goal_tree_nodes, b.stats.goal_tree_nodes, "{what}");
}

#[test]
fn rrt_connect_path_is_the_same_for_any_unreached_time_limit_and_under_load() {
    let (start, goal) = ([0.1, 0.1], [0.9, 0.1]);
    let reference = rrt_connect(f64::INFINITY)
        .plan(&Wall, &start, &goal)
        .unwrap();
    assert!(reference.status.is_reached(), "{:?}", reference.status);
    assert!(!reference.stats.time_limited);
    // Round the wall's top (y > 0.8): every vertex clear of it, not the blocked straight line.
    assert!(
        reference.path.iter().any(|q| q[1] > 0.8),
        "{:?}",
        reference.path
    );
    assert!(reference.path.iter().all(|q| Wall.clearance(q) >= 0.01));
    for budget in UNREACHED_BUDGETS_S {
        let plan = rrt_connect(budget).plan(&Wall, &start, &goal).unwrap();
        same_joint_plan(&reference, &plan, &format!("time budget {budget} s"));
        assert!(!plan.stats.time_limited);
    }
    let busy = with_busy_thread(|| rrt_connect(3600.0).plan(&Wall, &start, &goal).unwrap());
    same_joint_plan(&reference, &busy, "with a busy second thread");
    assert!(!busy.stats.time_limited);
}

#[test]
fn a_run_the_clock_stops_reports_it_and_a_budget_stop_does_not() {
    let (c, s) = poles();
    let obs: [&dyn DistanceField; 2] = [&c, &s];
    let problem = Problem::new(START, GOAL, &obs)
        .with_clearance(0.005)
        .unwrap();
    let apf = |budget_s: f64, max_steps: usize| {
        Apf::new(ApfOptions {
            time_budget_s: budget_s,
            max_steps,
            ..ApfOptions::improved().with_mode(Mode::Spatial)
        })
        .unwrap()
    };
    // A zero budget: the clock stops every planner before its first step.
    let clocked: [Box<dyn Planner>; 2] = [Box::new(apf(0.0, 1000)), Box::new(rrt_star(0.0))];
    for p in &clocked {
        let plan = p.plan(&problem).unwrap();
        assert!(
            matches!(plan.status, Status::TimeBudgetSpent { .. }),
            "{}: {:?}",
            p.name(),
            plan.status
        );
        assert!(plan.stats.time_limited, "{}", p.name());
    }
    // The deterministic budgets: stopped, reproducibly, and not by the clock.
    let budgeted: [Box<dyn Planner>; 2] = [
        Box::new(apf(f64::INFINITY, 2)),
        Box::new(
            RrtStar::new(RrtStarOptions {
                max_iterations: 3,
                ..RrtStarOptions::default()
            })
            .unwrap(),
        ),
    ];
    for p in &budgeted {
        let plan = p.plan(&problem).unwrap();
        assert!(
            matches!(plan.status, Status::StepBudgetSpent { .. }),
            "{}: {:?}",
            p.name(),
            plan.status
        );
        assert!(!plan.stats.time_limited, "{}", p.name());
    }
    let (start, goal) = ([0.1, 0.1], [0.9, 0.1]);
    let plan = rrt_connect(0.0).plan(&Wall, &start, &goal).unwrap();
    assert!(
        matches!(plan.status, JointStatus::TimeBudgetSpent { .. }),
        "{:?}",
        plan.status
    );
    assert!(plan.stats.time_limited);
    let plan = RrtConnect::new(RrtConnectOptions {
        max_iterations: 1,
        ..RrtConnectOptions::default()
    })
    .unwrap()
    .plan(&Wall, &start, &goal)
    .unwrap();
    assert!(
        matches!(plan.status, JointStatus::IterationBudgetSpent { .. }),
        "{:?}",
        plan.status
    );
    assert!(!plan.stats.time_limited);
}
