//! Unit tests of the scenario loader: SI conversion, defaults from the leaf crates, every
//! problem at once with its key and line.

use apf_plan::ApfOptions;
use cosine_ga::GaConfig;
use glam::DVec3;

use super::*;

const GENERAL: &str = include_str!("../../../../scenarios/paper/general-obstacle.toml");

fn problems(src: &str) -> Vec<Diagnostic> {
    parse(src, "test.toml", "test")
        .expect_err("should fail")
        .diagnostics
}

#[test]
fn an_angle_beyond_one_turn_is_an_error_at_its_key() {
    // Found by the long fuzz run (seed 3): a tool pitch of -1e308 deg planned a 4094-point
    // path for 59 s; its remainder modulo a turn is lost.
    let base = GENERAL;
    let src = base.replace(
        "tool = { pitch = 0, yaw = 0 }",
        "tool = { pitch = -1e308, yaw = 400 }",
    );
    assert_ne!(src, base, "the premise: the tool line is there");
    let ps = problems(&src);
    for (key, needle) in [
        (
            "task.tool.pitch",
            "must be within ±360 deg, found -1e308 deg",
        ),
        ("task.tool.yaw", "must be within ±360 deg, found 400 deg"),
    ] {
        let p = ps.iter().find(|p| p.key == key);
        let p = p.unwrap_or_else(|| panic!("no problem for {key}: {ps:#?}"));
        assert!(p.message.contains(needle), "{p}");
    }
    // One turn itself is fine.
    let turn = base.replace(
        "tool = { pitch = 0, yaw = 0 }",
        "tool = { pitch = -360, yaw = 360 }",
    );
    assert!(parse(&turn, "test.toml", "test").is_ok());
}

#[test]
fn paper_scenario_converts_to_si() {
    let s = parse(GENERAL, "general-obstacle.toml", "x").expect("valid");
    assert_eq!(s.name, "general-obstacle");
    assert!((s.task.start - DVec3::new(0.59, 0.0, 0.15)).length() < 1e-12);
    assert!((s.planner.improved.step - 0.03).abs() < 1e-12);
    assert!((s.planner.improved.influence_distance - 0.04).abs() < 1e-12);
    // 20.5 cm^3 = 20.5e-6 m^3 for n = 1.
    let eps = s.planner.improved.repulsion_gain;
    assert!((eps - 20.5e-6).abs() < 1e-15, "{eps}");
    let robot = s.robot.expect("robot");
    assert!((robot.limits[0].velocity - 120f64.to_radians()).abs() < 1e-12);
    assert!((robot.limits[4].acceleration - 75f64.to_radians()).abs() < 1e-12);
    match s.obstacles[0] {
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => {
            assert!((center - DVec3::new(0.53, 0.10, 0.20)).length() < 1e-12);
            assert!((radius - 0.01).abs() < 1e-12);
            assert!((height - 0.40).abs() < 1e-12);
        }
        other => panic!("expected a cylinder, got {other:?}"),
    }
    assert_eq!(s.timing.ga.encoding.bits, 9);
    assert_eq!(s.timing.ga.population, 30);
}

#[test]
fn defaults_are_the_papers() {
    let s = parse(
        "[task]\nstart = [0.5, 0, 0.1]\ngoal = [0.4, 0.2]\n",
        "t",
        "fallback",
    )
    .expect("valid");
    assert_eq!(s.name, "fallback");
    assert!(s.robot.is_none());
    assert!((s.task.goal.z).abs() < 1e-15, "two coordinates mean z = 0");
    assert_eq!(
        s.planner.improved,
        ApfOptions {
            time_budget_s: 60.0, // the documented safety net (scenarios/README.md)
            ..ApfOptions::improved()
        }
    );
    assert_eq!(
        s.timing.ga,
        GaConfig {
            seed: 1,
            ..GaConfig::paper()
        }
    );
    assert_eq!(s.timing.method, TimingMethod::CosineGa);
    assert!((s.output.sample_rate - 1000.0).abs() < 1e-12);
}

#[test]
fn every_problem_is_reported_at_once_with_its_line() {
    let src = "\
name = \"bad\"
colour = \"red\"
[units]
length = \"furlong\"
[robot]
preset = \"paper-5dof\"
max_velocity = [120, 120, 120, 150]
max_acceleration = [50, 50, nan, 75, 75]
[task]
start = [59, 0, 15]
goal = \"here\"
[[obstacles]]
shape = \"sphere\"
center = [1, 2, 3]
radius = -1
[planner]
step = 0
max_steps = 1.5
";
    let ps = problems(src);
    let find = |key: &str| {
        ps.iter()
            .find(|p| p.key == key)
            .unwrap_or_else(|| panic!("no problem for {key}: {ps:#?}"))
    };
    assert_eq!(find("colour").line, 2);
    assert_eq!(find("units.length").line, 4);
    assert!(find("units.length").message.contains("furlong"));
    assert_eq!(find("robot.max_velocity").line, 7);
    assert!(
        find("robot.max_velocity")
            .message
            .contains("expected 5 numbers, found 4")
    );
    assert_eq!(find("robot.max_acceleration[2]").line, 8);
    assert!(find("robot.max_acceleration[2]").message.contains("finite"));
    assert_eq!(find("task.goal").line, 11);
    assert_eq!(find("obstacles[0].radius").line, 15);
    assert!(find("obstacles[0].radius").message.contains("found -1"));
    assert_eq!(find("planner.step").line, 17);
    assert!(find("planner.max_steps").message.contains("integer"));
    assert_eq!(ps.len(), 8, "{ps:#?}");
}

#[test]
fn syntax_errors_carry_a_line() {
    let ps = problems("[task]\nstart = [1, 2\n");
    assert_eq!(ps.len(), 1);
    assert!(ps[0].line >= 2, "{ps:?}");
    assert!(ps[0].message.contains("TOML syntax"));
}

#[test]
fn missing_task_and_wrong_section_types() {
    let ps = problems("planner = 3\n");
    assert!(
        ps.iter()
            .any(|p| p.key == "planner" && p.message.contains("table"))
    );
    assert!(
        ps.iter()
            .any(|p| p.key == "task" && p.message.contains("missing"))
    );
}

#[test]
fn custom_robot_needs_limits_for_every_joint() {
    let src = "\
[robot]
convention = \"standard\"
links = [{ a = 0.3 }, { a = 0.2, min = 10, max = -10 }]
max_velocity = [1, 1]
[task]
start = [0.5, 0, 0]
goal = [0.4, 0, 0]
";
    let ps = problems(src);
    assert!(ps.iter().any(|p| p.key == "robot.links[1].min"), "{ps:#?}");
    assert!(
        ps.iter()
            .any(|p| p.key == "robot.max_acceleration" && p.message.contains("missing"))
    );
}

#[test]
fn shape_properties_are_checked() {
    let src = "\
[task]
start = [0.5, 0, 0]
goal = [0.4, 0, 0]
[[obstacles]]
shape = \"box\"
center = [0, 0, 0]
radius = 1
[[obstacles]]
shape = \"cylinder\"
center = [0, 0, 0]
radius = 1
";
    let ps = problems(src);
    assert!(
        ps.iter()
            .any(|p| p.key == "obstacles[0].radius" && p.message.contains("box"))
    );
    assert!(
        ps.iter()
            .any(|p| p.key == "obstacles[1].height" && p.message.contains("missing"))
    );
}

#[test]
fn timing_ranges_are_checked() {
    let src = "\
[task]
start = [0.5, 0, 0]
goal = [0.4, 0, 0]
[timing]
method = \"fastest\"
time_range = [5, 0]
crossover = [0.7, 1.5]
population = 1
bits = 64
";
    let ps = problems(src);
    for key in [
        "timing.method",
        "timing.time_range",
        "timing.crossover[1]",
        "timing.population",
        "timing.bits",
    ] {
        assert!(
            ps.iter().any(|p| p.key == key),
            "no problem for {key}: {ps:#?}"
        );
    }
}

/// Regression: `seed = 0xff` was rejected as out of range and `seed = 0xdeadbeef` became
/// 11386607 (the digits decoded twice); now the toml crate decodes every base once.
#[test]
fn integers_in_any_base_are_decoded_once() {
    let src = "[task]\nstart = [0.5, 0, 0]\ngoal = [0.4, 0, 0]\n[timing]\nseed = 0xdeadbeef\nbits = 0b1010\n[planner]\nseed = 0o777\nmax_steps = 0xff\n";
    let s = parse(src, "t", "t").expect("valid");
    assert_eq!(s.timing.ga.seed, 3_735_928_559);
    assert_eq!(s.timing.ga.encoding.bits, 10);
    assert_eq!(s.planner.rrt.seed, 511);
    assert_eq!(s.planner.improved.max_steps, 255);
    assert_eq!(s.planner.classic.max_steps, 255);
}

/// The file's choices map onto the leaf crates' enums and the improved and classic gains
/// onto their own SI powers (length^(4-n) and length^3).
#[test]
fn choices_and_gains_map_onto_the_leaf_types() {
    let src = "[units]\nlength = \"cm\"\n[task]\nstart = [50, 0, 0]\ngoal = [40, 0, 0]\n[planner]\nmode = \"planar\"\nforce = \"gradient\"\ninfluence_from = \"center\"\nrepulsion_gain = 2\ngoal_exponent = 2\n";
    let s = parse(src, "t", "t").expect("valid");
    let p = s.planner;
    assert_eq!(p.improved.mode, apf_plan::Mode::Planar);
    assert_eq!(p.rrt.mode, apf_plan::Mode::Planar);
    assert_eq!(p.improved.repulsion, apf_plan::Repulsion::Exact);
    assert_eq!(p.improved.influence, apf_plan::Influence::Centre);
    assert_eq!(p.classic.repulsion, apf_plan::Repulsion::Classic);
    assert!((p.improved.repulsion_gain - 2.0 * 0.01f64.powi(2)).abs() < 1e-18);
    assert!((p.classic.repulsion_gain - 2.0 * 0.01f64.powi(3)).abs() < 1e-18);
    let ps = problems(
        "[task]\nstart = [0.5, 0]\ngoal = [0.4, 0]\n[planner]\nforce = \"strong\"\nmode = 3\n",
    );
    assert!(
        ps[0].message.contains("`paper`") && ps[0].message.contains("`gradient`"),
        "{ps:?}"
    );
    assert!(
        ps[1].message.contains("expected a string, found integer"),
        "{ps:?}"
    );
}

/// A duplicate key inside an array of tables is located in the right element.
#[test]
fn duplicate_key_path_in_an_array_of_tables() {
    let src = "[task]\nstart = [0.5, 0]\ngoal = [0.4, 0]\n[[obstacles]]\nshape = \"sphere\"\nradius = 1\n[[obstacles]]\nshape = \"sphere\"\nradius = 1\nradius = 2\n";
    let ps = problems(src);
    assert_eq!(ps.len(), 1, "{ps:?}");
    assert_eq!(ps[0].key, "obstacles[1].radius");
    assert_eq!(ps[0].line, 10);
    assert!(ps[0].message.contains("first defined on line 9"), "{ps:?}");
}

const NEW_KEYS: &str = "\
[units]
length = \"cm\"
[robot]
preset = \"paper-5dof\"
max_jerk = [300, 300, 300, 400, 0x1f4]
[task]
start = [59, 0, 15]
goal = [45, 20, 0]
branch = \"elbow-down\"
tool = { pitch = 0, hold = false }
[[obstacles]]
shape = \"ground\"
height = -2
[planner]
path_tolerance = 0.25
[timing]
motion = \"optimal\"
";

/// Every key of the second pass (ground, branch, hold, path tolerance, jerk, motion) lands
/// in SI where the model says.
#[test]
fn new_keys_load_into_the_model() {
    let s = parse(NEW_KEYS, "t", "t").expect("valid");
    assert_eq!(s.task.branch, BranchChoice::ElbowDown);
    assert!(!s.task.tool.hold);
    assert_eq!(s.obstacles, vec![Obstacle::Ground { height: -0.02 }]);
    let tolerance = s.planner.path_tolerance.expect("set");
    assert!((tolerance - 0.0025).abs() < 1e-15, "{tolerance}");
    assert!((s.planner.path_tolerance_or_default() - 0.0025).abs() < 1e-15);
    assert_eq!(s.timing.motion, Motion::Optimal);
    let robot = s.robot.expect("robot");
    let jerks: Vec<f64> = robot.limits.iter().map(|l| l.jerk.expect("jerk")).collect();
    let want = [300.0, 300.0, 300.0, 400.0, 500.0].map(f64::to_radians);
    assert!(
        jerks.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
        "{jerks:?}"
    );
    // Velocity and acceleration keep Table 1.
    assert!((robot.limits[3].velocity - 150f64.to_radians()).abs() < 1e-12);
    let smooth = parse(&NEW_KEYS.replace("optimal", "smooth"), "t", "t").expect("valid");
    assert_eq!(smooth.timing.motion, Motion::Smooth);
}

#[test]
fn new_keys_default_to_the_papers_behaviour() {
    let s = parse(GENERAL, "g", "g").expect("valid");
    assert_eq!(s.task.branch, BranchChoice::Auto);
    assert!(s.task.tool.hold);
    assert_eq!(s.planner.path_tolerance, None);
    assert!((s.planner.path_tolerance_or_default() - 0.005).abs() < 1e-15);
    assert!(
        s.robot
            .expect("robot")
            .limits
            .iter()
            .all(|l| l.jerk.is_none())
    );
    assert_eq!(s.timing.motion, Motion::RestToRest);
}

#[test]
fn new_keys_errors_name_key_and_line() {
    let src = "\
[robot]
preset = \"paper-5dof\"
max_jerk = [1, 1, 1, 1]
[task]
start = [0.59, 0, 0.15]
goal = [0.45, 0.2, 0]
branch = \"elbow-sideways\"
tool = { hold = 1 }
[[obstacles]]
shape = \"ground\"
[[obstacles]]
shape = \"ground\"
height = 0.1
[[obstacles]]
shape = \"ground\"
height = 2e4
radius = 1
[planner]
path_tolerance = 0
[timing]
motion = \"fast\"
";
    let ps = problems(src);
    for (key, line, needle) in [
        ("robot.max_jerk", 3, "expected 5 numbers, found 4"),
        (
            "task.branch",
            7,
            "expected one of `auto`, `elbow-up`, `elbow-down`, found `elbow-sideways`",
        ),
        ("task.tool.hold", 8, "expected a boolean"),
        (
            "obstacles[1].shape",
            12,
            "at most one ground is allowed; `obstacles[0]` is one already",
        ),
        (
            "obstacles[2].height",
            16,
            "must be within ±10000 m, found 20000 m",
        ),
        ("obstacles[2].radius", 17, "unknown key for the ground"),
        ("planner.path_tolerance", 19, "must be > 0, found 0 m"),
    ] {
        let p = ps.iter().find(|p| p.key == key);
        let p = p.unwrap_or_else(|| panic!("no problem for {key}: {ps:#?}"));
        assert_eq!(p.line, line, "{p}");
        assert!(p.message.contains(needle), "{p}");
    }
    assert_eq!(
        ps[0].column, 12,
        "the column of `max_jerk`'s value: {}",
        ps[0]
    );
    let motion = ps
        .iter()
        .find(|p| p.key == "timing.motion")
        .expect("motion");
    assert_eq!(motion.line, 21);
    for name in ["rest-to-rest", "via", "smooth", "optimal"] {
        assert!(motion.message.contains(&format!("`{name}`")), "{motion}");
    }
    assert_eq!(ps.len(), 8, "{ps:#?}");
}

#[test]
fn jerk_must_be_positive_and_finite_per_joint() {
    let src = "[robot]\npreset = \"paper-5dof\"\nmax_jerk = [1, -1, nan, inf, 0]\n[task]\nstart = [0.59, 0, 0.15]\ngoal = [0.45, 0.2, 0]\n[planner]\npath_tolerance = 1e5\n";
    let ps = problems(src);
    let keys: Vec<&str> = ps.iter().map(|p| p.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "robot.max_jerk[1]",
            "robot.max_jerk[2]",
            "robot.max_jerk[3]",
            "robot.max_jerk[4]",
            "planner.path_tolerance"
        ],
        "{ps:#?}"
    );
    assert!(ps[0].message.contains("must be > 0, found -1"));
    assert!(ps[1].message.contains("finite") && ps[2].message.contains("finite"));
    assert!(
        ps[4].message.contains("<= 10000 m, found 100000 m"),
        "{}",
        ps[4]
    );
}

/// The ground's field is the plane: at points over the workcell its distance is the
/// height above `z = height`, re-computed here independently.
#[test]
fn ground_field_is_the_height_above_the_plane() {
    let fields = crate::run::obstacle_fields(&[Obstacle::Ground { height: 0.1 }]).expect("field");
    for p in [
        DVec3::new(0.5, 0.2, 0.3),
        DVec3::new(-40.0, 900.0, 0.1),
        DVec3::new(3.0, -2.0, 25.0),
    ] {
        let d = fields[0].distance(p);
        assert!((d - (p.z - 0.1)).abs() < 1e-9, "{p}: {d}");
    }
    assert!(
        fields[0].distance(DVec3::new(0.0, 0.0, 0.05)) < 0.0,
        "below is inside"
    );
}

/// Regression: `symbol()` and `name()` allocated a `String` per call; the names are now
/// the `&'static str` of one table per choice, and `parse` inverts them.
#[test]
fn choice_names_are_static_and_parse_back() {
    let symbol: &'static str = LengthUnit::Cm.symbol();
    assert_eq!(symbol, "cm");
    assert_eq!(AngleUnit::Rad.symbol(), "rad");
    for &(name, m) in Motion::ALL {
        assert_eq!(m.name(), name);
        assert_eq!(Motion::parse(name), Some(m));
    }
    assert_eq!(TimingMethod::parse("exact"), Some(TimingMethod::Exact));
    assert_eq!(PlannerMethod::RrtStar.name(), "rrt-star");
    assert_eq!(BranchChoice::parse("elbow-up"), Some(BranchChoice::ElbowUp));
    assert_eq!(TimingMethod::parse("fastest"), None);
}

/// A tour without start and goal: the keys of `[task]` and `[[balls]]` (cm).
const TOUR: &str = "[units]\nlength = \"cm\"\n[task]\nbasket = [15, -40, 14]\n\
    [[balls]]\nposition = [35, 20, 3.3]\n[[balls]]\nposition = [45, 30]\n";

#[test]
fn tour_keys_convert_to_si_with_their_defaults() {
    let s = parse(TOUR, "t", "t").expect("valid");
    let t = s.tour.as_ref().expect("tour");
    assert_eq!(t.balls.len(), 2);
    assert!((t.balls[0] - DVec3::new(0.35, 0.2, 0.033)).length() < 1e-12);
    assert!(t.balls[1].z.abs() < 1e-15, "two coordinates mean z = 0");
    assert!((t.basket - DVec3::new(0.15, -0.4, 0.14)).length() < 1e-12);
    assert_eq!(t.capacity, DEFAULT_CAPACITY);
    assert!((t.approach_height - DEFAULT_APPROACH_HEIGHT).abs() < 1e-15);
    assert!((t.dwell - DEFAULT_DWELL).abs() < 1e-15);
    assert_eq!(t.home, t.basket, "home defaults to the basket");
    // No start and goal: the task's ends are home and the basket.
    assert_eq!((s.task.start, s.task.goal), (t.home, t.basket));
    assert!(!s.gives("task.start"));
    let s = parse(
        &TOUR.replace(
            "basket = [15, -40, 14]\n",
            "basket = [15, -40, 14]\ncapacity = 3\napproach_height = 8\ndwell = 0.5\nhome = [30, 0, 20]\n",
        ),
        "t",
        "t",
    )
    .expect("valid");
    let t = s.tour.expect("tour");
    assert_eq!(t.capacity, 3);
    assert!(
        (t.approach_height - 0.08).abs() < 1e-12,
        "given in the file's unit"
    );
    assert!((t.dwell - 0.5).abs() < 1e-15);
    assert!((t.home - DVec3::new(0.3, 0.0, 0.2)).length() < 1e-12);
}

#[test]
fn start_goal_scenarios_have_no_tour() {
    let s = parse(GENERAL, "general-obstacle.toml", "x").expect("valid");
    assert!(s.tour.is_none());
    assert!(s.gives("task.start"));
}

/// The problems of `TOUR` with `line` added to `[task]`.
fn tour_problem(line: &str) -> Vec<Diagnostic> {
    problems(&TOUR.replace(
        "[[balls]]\nposition = [35",
        &format!("{line}\n[[balls]]\nposition = [35"),
    ))
}

#[test]
fn task_capacity_must_be_a_positive_integer() {
    let p = tour_problem("capacity = 0");
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "task.capacity");
    assert!(p[0].message.contains("[1, 1000]"), "{}", p[0].message);
}

#[test]
fn task_approach_height_is_bounded_in_file_units() {
    let p = tour_problem("approach_height = -1");
    assert_eq!(p[0].key, "task.approach_height", "{p:?}");
    let p = tour_problem("approach_height = 500");
    assert_eq!(p[0].key, "task.approach_height", "{p:?}");
    assert!(p[0].message.contains("100 cm"), "{}", p[0].message);
}

#[test]
fn task_dwell_is_bounded() {
    let p = tour_problem("dwell = 4000");
    assert_eq!(p[0].key, "task.dwell", "{p:?}");
    assert!(p[0].message.contains("3600"), "{}", p[0].message);
}

#[test]
fn task_home_must_be_a_point() {
    let p = tour_problem("home = \"basket\"");
    assert_eq!(p[0].key, "task.home", "{p:?}");
}

#[test]
fn balls_position_is_required() {
    let p = problems(&TOUR.replace("position = [45, 30]", "pos = [45, 30]"));
    let keys: Vec<&str> = p.iter().map(|d| d.key.as_str()).collect();
    assert!(keys.contains(&"balls[1].position"), "{p:?}");
    assert!(keys.contains(&"balls[1].pos"), "the unknown key too: {p:?}");
}

#[test]
fn balls_need_a_task_basket() {
    let p = problems(&TOUR.replace("basket = [15, -40, 14]\n", ""));
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "task.basket");
    assert!(
        p[0].message.contains("missing required key"),
        "{}",
        p[0].message
    );
}

#[test]
fn a_task_basket_needs_balls() {
    let p = problems("[task]\nbasket = [15, -40, 14]\n");
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "balls");
    assert!(
        p[0].message.contains("at least one [[balls]]"),
        "{}",
        p[0].message
    );
}

#[test]
fn task_pick_all_is_a_boolean() {
    let s = parse(
        &TOUR.replace(
            "basket = [15, -40, 14]\n",
            "basket = [15, -40, 14]\npick_all = true\n",
        ),
        "t",
        "t",
    )
    .expect("valid");
    assert!(s.tour.expect("tour").pick_all);
    let p = tour_problem("pick_all = 1");
    assert_eq!(p[0].key, "task.pick_all", "{p:?}");
}

/// `task.tool.max_tilt` in the file's angle unit, 2 deg by default, and within (0, 90] deg:
/// an error names the key, the value and the limit.
#[test]
fn the_tool_tilt_key_loads_in_file_units_and_is_bounded() {
    let s = parse(GENERAL, "g", "g").expect("valid");
    assert!((s.task.tool.max_tilt - 2f64.to_radians()).abs() < 1e-15);
    assert_eq!(s.task.tool.held_tilt(), Some(s.task.tool.max_tilt));
    let with = |tool: &str| NEW_KEYS.replace("tool = { pitch = 0, hold = false }", tool);
    let s = parse(&with("tool = { max_tilt = 5 }"), "t", "t").expect("valid");
    assert!((s.task.tool.max_tilt - 5f64.to_radians()).abs() < 1e-15);
    // Not held: no tilt to keep.
    let s = parse(&with("tool = { max_tilt = 5, hold = false }"), "t", "t").expect("valid");
    assert_eq!(s.task.tool.held_tilt(), None);
    for bad in ["0", "-1", "91"] {
        let ps = problems(&with(&format!("tool = {{ max_tilt = {bad} }}")));
        assert_eq!(ps.len(), 1, "{bad}: {ps:?}");
        assert_eq!(ps[0].key, "task.tool.max_tilt", "{ps:?}");
        assert!(
            ps[0].message.contains(&format!("found {bad} deg")),
            "{}",
            ps[0].message
        );
    }
    let ps = problems(&with("tool = { max_tilt = 91 }"));
    assert!(
        ps[0].message.contains("must be > 0 and <= 90 deg"),
        "{}",
        ps[0].message
    );
}

/// Angle rates speak the file's angle unit per second (`deg/s`, `rad/s^2`, ...).
#[test]
fn an_angle_rate_error_names_its_unit() {
    let base = GENERAL;
    for (key, unit) in [
        ("max_velocity", "deg/s"),
        ("max_acceleration", "deg/s^2"),
        ("max_jerk", "deg/s^3"),
    ] {
        let bad = format!("{key} = [1, 1, -2, 1, 1]");
        let src = [
            "max_velocity = [120, 120, 120, 150, 150]",
            "max_acceleration = [50, 50, 50, 75, 75]",
        ]
        .iter()
        .find(|line| line.starts_with(key))
        .map_or_else(
            || base.replace("[robot]", &format!("[robot]\n{bad}")),
            |line| base.replace(line, &bad),
        );
        assert!(src.contains(&bad), "the premise: the key is in the file");
        let ps = problems(&src);
        let p = ps
            .iter()
            .find(|p| p.key.starts_with(&format!("robot.{key}")));
        let p = p.unwrap_or_else(|| panic!("no problem for {key}: {ps:#?}"));
        assert!(p.message.contains(&format!("found -2 {unit}")), "{p}");
        let rad = src.replace("angle = \"deg\"", "angle = \"rad\"");
        assert_ne!(rad, src, "the premise: the file's angle unit is deg");
        let ps = problems(&rad);
        let p = ps
            .iter()
            .find(|p| p.key.starts_with(&format!("robot.{key}")));
        let unit = unit.replace("deg", "rad");
        assert!(
            p.is_some_and(|p| p.message.contains(&format!("found -2 {unit}"))),
            "{ps:#?}"
        );
    }
}
