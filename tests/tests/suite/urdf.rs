//! URDF import and export on real description packages (fixtures in
//! `tests/fixtures/urdf/`, licences beside them): the imported table's FK
//! against FK walked straight from the URDF by an independent walker
//! (nalgebra's Euler angles and axis-angle rotations over roxmltree), and the
//! exported URDF against the calibrated model.

use std::path::PathBuf;

use etalon::nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use etalon::urdf::{ExportOptions, Urdf, export, import};
use etalon::{Chain, Model, Robot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn fixture(name: &str) -> (String, String) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/urdf")
        .join(name);
    (std::fs::read_to_string(&path).unwrap(), path.display().to_string())
}

/// One joint as the walker sees it.
struct WJoint {
    kind: String,
    parent: String,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    limits: Option<(f64, f64)>,
}

fn nums(s: Option<&str>, default: [f64; 3]) -> [f64; 3] {
    match s {
        Some(s) => {
            let v: Vec<f64> = s.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        }
        None => default,
    }
}

/// The URDF's own FK: the product of origin(xyz, rpy) and the joint motion
/// from `base` to `tip`, and the moving joints' limits in chain order.
struct Walker {
    chain: Vec<WJoint>,
}

impl Walker {
    fn new(text: &str, base: &str, tip: &str) -> Walker {
        let doc = roxmltree::Document::parse(text).unwrap();
        let joints: Vec<(String, WJoint)> = doc
            .root_element()
            .children()
            .filter(|n| n.is_element() && n.tag_name().name() == "joint")
            .map(|n| {
                let el = |t: &str| n.children().find(|c| c.is_element() && c.tag_name().name() == t);
                let link = |t: &str| el(t).unwrap().attribute("link").unwrap().to_string();
                let o = el("origin");
                let xyz = nums(o.and_then(|o| o.attribute("xyz")), [0.0; 3]);
                let rpy = nums(o.and_then(|o| o.attribute("rpy")), [0.0; 3]);
                let origin = Isometry3::from_parts(
                    Translation3::new(xyz[0], xyz[1], xyz[2]),
                    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
                );
                let a = nums(el("axis").and_then(|a| a.attribute("xyz")), [1.0, 0.0, 0.0]);
                let limits = el("limit").map(|l| {
                    let g = |k| l.attribute(k).map_or(0.0, |s: &str| s.parse().unwrap());
                    (g("lower"), g("upper"))
                });
                (
                    link("child"),
                    WJoint {
                        kind: n.attribute("type").unwrap().to_string(),
                        parent: link("parent"),
                        origin,
                        axis: Vector3::new(a[0], a[1], a[2]),
                        limits,
                    },
                )
            })
            .collect();
        let mut chain = Vec::new();
        let mut at = tip.to_string();
        while at != base {
            let (_, j) = joints.iter().find(|(c, _)| *c == at).expect("tip below base");
            at = j.parent.clone();
            chain.push(WJoint {
                kind: j.kind.clone(),
                parent: j.parent.clone(),
                origin: j.origin,
                axis: j.axis,
                limits: j.limits,
            });
        }
        chain.reverse();
        Walker { chain }
    }

    fn moving(&self) -> impl Iterator<Item = &WJoint> {
        self.chain.iter().filter(|j| j.kind != "fixed")
    }

    fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        let mut k = 0;
        for j in &self.chain {
            t *= j.origin;
            let axis = Unit::new_normalize(j.axis);
            match j.kind.as_str() {
                "revolute" | "continuous" => {
                    t *= UnitQuaternion::from_axis_angle(&axis, q[k]);
                    k += 1;
                }
                "prismatic" => {
                    t *= Translation3::from(axis.into_inner() * q[k]);
                    k += 1;
                }
                _ => {}
            }
        }
        t
    }

    fn random_q(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.moving()
            .map(|j| match j.limits {
                Some((lo, hi)) if hi > lo && j.kind != "continuous" => rng.random_range(lo..=hi),
                _ if j.kind == "prismatic" => rng.random_range(-0.2..0.2),
                _ => rng.random_range(-4.0..4.0),
            })
            .collect()
    }
}

fn max_difference(model: &Model, walker: &Walker, seed: u64) -> f64 {
    let chain = Chain::new(model.clone());
    let prep = chain.prepare(&model.xi());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q = walker.random_q(&mut rng);
        let t = walker.fk(&q);
        let p = chain.pose(&prep, &q);
        let r = t.rotation.to_rotation_matrix();
        worst = worst
            .max((p.pos - t.translation.vector).abs().max())
            .max((p.rot - r.matrix()).abs().max());
    }
    worst
}

/// Eight description packages, with a prismatic joint (PR2's torso,
/// Panda's finger), continuous joints (PR2, Kinova, Bravo, pendulum), chains
/// that start inside a tree (PR2 from base_link, ANYmal's leg, Baxter's arm)
/// and fixed joints with rotations (UR5's tool0, Panda's hand, Baxter).
const CASES: &[(&str, Option<&str>, Option<&str>)] = &[
    ("ur5.urdf", None, Some("tool0")),
    ("panda.urdf", None, Some("panda_hand_tcp")),
    ("panda.urdf", Some("panda_link0"), Some("panda_leftfinger")),
    ("kinova.urdf", None, Some("j2s6s200_end_effector")),
    ("z1.urdf", None, None),
    ("baxter.urdf", Some("torso"), Some("left_gripper")),
    ("pr2.urdf", Some("base_link"), Some("r_gripper_tool_frame")),
    ("bravo7.urdf", None, Some("contact_point")),
    ("anymal_c.urdf", Some("base"), Some("LF_FOOT")),
    ("double_pendulum.urdf", None, None),
];

#[test]
fn imported_tables_reproduce_the_urdf_fk() {
    for (i, (file, base, tip)) in CASES.iter().enumerate() {
        let (text, path) = fixture(file);
        let urdf = Urdf::parse(&text, &path).unwrap();
        let imp = import(&urdf, *base, *tip).unwrap_or_else(|e| panic!("{file}: {e}"));
        let walker = Walker::new(&text, &imp.base, &imp.tip);
        assert_eq!(imp.model.n_readings(), walker.moving().count(), "{file}");
        let worst = max_difference(&imp.model, &walker, i as u64);
        assert!(
            worst < 1e-12,
            "{file} {base:?}..{tip:?}: FK differs by {worst:e}\n{}",
            imp.yaml
        );
        // The file is what the model is: it parses back to the same table.
        let again = Model::from_yaml_str(&imp.yaml, file).unwrap();
        assert_eq!(again, imp.model);
    }
}

#[test]
fn imported_tables_read_like_hand_written_ones() {
    let (text, path) = fixture("panda.urdf");
    let imp = import(&Urdf::parse(&text, &path).unwrap(), None, Some("panda_link8")).unwrap();
    let m = &imp.model;
    // Quarter turns are exact, lengths are the catalogue's, nothing is 1e-17.
    let deg = |v: f64| v.to_degrees();
    let alphas: Vec<f64> = m.joints.iter().map(|j| deg(j.alpha).abs()).collect();
    assert_eq!(alphas, [0.0, 90.0, 90.0, 90.0, 90.0, 90.0, 90.0], "{}", imp.yaml);
    assert_eq!(m.joints[0].r, 0.333);
    assert_eq!(m.joints[2].r, 0.316);
    assert_eq!(m.joints[3].d, 0.0825);
    assert_eq!(m.joints[4].r, 0.384);
    assert_eq!(m.joints[6].d, 0.088);
    assert_eq!(m.base, Default::default(), "{}", imp.yaml);
    assert!(!imp.yaml.contains("e-1"), "{}", imp.yaml);
    assert_eq!(m.joints[0].name.as_deref(), Some("panda_joint1"));
    let (lo, hi) = m.joints[0].limits.unwrap();
    assert!((lo + 2.8973).abs() < 1e-12 && (hi - 2.8973).abs() < 1e-12);
    assert!(imp.yaml.contains("units: { length: m, angle: deg }"));
    // The PR2's torso is prismatic; continuous joints have no limits.
    let (text, path) = fixture("pr2.urdf");
    let imp = import(
        &Urdf::parse(&text, &path).unwrap(),
        Some("base_link"),
        Some("r_gripper_tool_frame"),
    )
    .unwrap();
    assert_eq!(imp.model.joints[0].sigma, etalon::model::Sigma::Prismatic);
    let roll = imp
        .model
        .joints
        .iter()
        .find(|j| j.name.as_deref() == Some("r_forearm_roll_joint"))
        .unwrap();
    assert_eq!(roll.limits, None);
}

fn error_of(text: &str, base: Option<&str>, tip: Option<&str>) -> String {
    match Urdf::parse(text, "bad.urdf").and_then(|u| import(&u, base, tip)) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_urdfs_are_clear_errors_with_file_and_line() {
    let j = |name: &str, kind: &str, parent: &str, child: &str| {
        format!(
            "  <joint name=\"{name}\" type=\"{kind}\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <axis xyz=\"0 0 1\"/>\n  </joint>\n"
        )
    };
    let robot = |body: &str| {
        format!(
            "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <link name=\"c\"/>\n{body}</robot>\n"
        )
    };
    let e = error_of(&robot(&j("j1", "planar", "a", "b")), Some("a"), Some("b"));
    assert!(e.starts_with("bad.urdf:5:") && e.contains("planar"), "{e}");
    let e = error_of(
        &robot(&(j("j1", "revolute", "a", "b") + &j("j2", "floating", "b", "c"))),
        None,
        None,
    );
    let e2 = error_of(&robot(&j("j1", "revolute", "a", "b")), None, None);
    assert!(e2.contains("several roots (a, c)") && e2.contains("--base"), "{e2}");
    assert!(e.starts_with("bad.urdf:10:") && e.contains("floating"), "{e}");
    let e = error_of(&robot(&j("j1", "revolute", "a", "nowhere")), Some("a"), Some("b"));
    assert!(e.starts_with("bad.urdf:5:") && e.contains("`nowhere`"), "{e}");
    let e = error_of(
        &robot(&(j("j1", "revolute", "a", "b") + &j("j2", "revolute", "b", "a"))),
        None,
        None,
    );
    assert!(e.contains("cycle") || e.contains("roots"), "{e}");
    let e = error_of(
        &robot(&(j("j1", "revolute", "a", "b") + &j("j2", "revolute", "a", "c"))),
        None,
        None,
    );
    assert!(e.contains("2 leaves (b, c)") && e.contains("--tip"), "{e}");
    let e = error_of("<robot name=\"r\">\n  <link name=\"a\">\n</robot>\n", None, None);
    assert!(e.starts_with("bad.urdf:3:") && e.contains("malformed XML"), "{e}");
    let e = error_of(
        "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n  <xacro:macro name=\"m\"/>\n</robot>\n",
        None,
        None,
    );
    assert!(e.starts_with("bad.urdf:2:") && e.contains("xacro"), "{e}");
    // In a comment it is not xacro (TALOS's URDF keeps one from its
    // source), and a tag after the comment still is.
    let commented = robot(&j("j1", "revolute", "a", "b")).replacen(
        "<robot name=\"r\">",
        "<robot name=\"r\">\n  <!-- was <xacro:include filename=\"arm.xacro\"/> -->",
        1,
    );
    assert!(commented.contains("<!-- was <xacro:"), "{commented}");
    etalon::urdf::Urdf::parse(&commented, "commented.urdf").expect("a comment is not xacro");
    let e = error_of(
        "<robot name=\"r\">\n<!-- <xacro:a/> -->\n  <xacro:macro name=\"m\"/>\n</robot>\n",
        None,
        None,
    );
    assert!(e.starts_with("bad.urdf:3:") && e.contains("xacro"), "{e}");
    let e = error_of(&robot(&j("j1", "revolute", "a", "b")), Some("a"), Some("zz"));
    assert!(e.contains("--tip `zz`: no such link"), "{e}");
    // A mimic joint on the chain.
    let (text, path) = fixture("panda.urdf");
    let e = import(&Urdf::parse(&text, &path).unwrap(), None, Some("panda_rightfinger"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("panda_finger_joint2") && e.contains("mimics `panda_finger_joint1`"),
        "{e}"
    );
    assert!(e.starts_with(&format!("{path}:")), "{e}");
}

/// A calibration-sized perturbation of every free parameter but the gears.
fn perturbed(m: &Model, seed: u64) -> Model {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut xi = m.xi();
    for (v, p) in xi.iter_mut().zip(m.free_params()) {
        if !p.name.ends_with(".gear") {
            *v += rng.random_range(-1e-3..1e-3);
        }
    }
    m.with_xi(&xi)
}

#[test]
fn exported_urdfs_move_the_links_by_the_calibration_only() {
    for (i, (file, base, tip)) in CASES.iter().enumerate() {
        let (text, path) = fixture(file);
        let urdf = Urdf::parse(&text, &path).unwrap();
        let imp = import(&urdf, *base, *tip).unwrap();
        // Nominal: the file comes back byte for byte.
        let same = export(&urdf, &imp.model, *base, *tip, &ExportOptions::default()).unwrap();
        assert!(same.urdf == text, "{file}: a nominal export changed {:?}", same.changed);
        assert!(same.changed.is_empty() && same.side_file.is_none());
        let cal = perturbed(&imp.model, 100 + i as u64);
        let world_ok = urdf.joints.iter().all(|j| j.child != imp.base);
        let opts = ExportOptions {
            world_link: world_ok.then(|| "measurement".to_string()),
            tool_link: None,
        };
        let out = export(&urdf, &cal, *base, *tip, &opts).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(out.side_file.is_none());
        // The robot file records its chain (and keeps it when written
        // again): the export needs no base and tip.
        let chain = imp.model.urdf.as_ref().expect("the chain recorded");
        assert_eq!(
            (chain.base.as_str(), chain.tip.as_str()),
            (imp.base.as_str(), imp.tip.as_str())
        );
        assert!(path.ends_with(&chain.file), "{path}: {chain:?}");
        let written = Model::from_yaml_str(&cal.to_yaml(&[]), "cal.yaml").unwrap();
        assert_eq!(written.urdf, imp.model.urdf);
        let recorded = export(&urdf, &cal, None, None, &opts).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(
            recorded.urdf == out.urdf,
            "{file}: the recorded chain exports otherwise"
        );
        let back = Urdf::parse(&out.urdf, "out.urdf").unwrap();
        // Only origins of the chain changed, elsewhere the text is the same.
        assert_eq!(
            back.joints.len(),
            urdf.joints.len() + usize::from(world_ok) + out.notes.iter().filter(|n| n.contains("added")).count()
        );
        for (a, b) in urdf.joints.iter().zip(&back.joints) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.axis, b.axis, "{file}: {} axis", a.name);
            let moved = (a.origin.pos - b.origin.pos).norm();
            if !out.changed.contains(&a.name) {
                assert_eq!(a.origin, b.origin, "{file}: {} moved", a.name);
            } else {
                assert!(moved < 0.05, "{file}: {} moved {moved} m", a.name);
            }
        }
        // The exported chain, from the measurement frame (or the base link
        // when the base cannot be written), is the calibrated model.
        let from = if world_ok { "measurement" } else { imp.base.as_str() };
        let tool = if back.has_link(&format!("{}_tool", imp.tip)) {
            format!("{}_tool", imp.tip)
        } else {
            imp.tip.clone()
        };
        let walker = Walker::new(&out.urdf, from, &tool);
        let mut check = cal.clone();
        if !world_ok {
            // The model's base frame relative to the base link.
            check.base = imp.model.base;
        }
        let worst = max_difference(&check, &walker, i as u64);
        assert!(worst < 1e-12, "{file}: exported FK differs by {worst:e}");
        // And the round trip: importing the export gives the calibrated FK.
        let re = import(&back, Some(from), Some(&tool)).unwrap();
        let worst = max_difference(&re.model, &walker, 7);
        assert!(worst < 1e-12, "{file}: re-import differs by {worst:e}");
    }
}

#[test]
fn gears_go_to_the_side_file() {
    let (text, path) = fixture("ur5.urdf");
    let urdf = Urdf::parse(&text, &path).unwrap();
    let imp = import(&urdf, None, Some("tool0")).unwrap();
    let k = imp.model.free_index("j2.gear").unwrap();
    let mut xi = imp.model.xi();
    xi[k] = 1.001;
    let out = export(
        &urdf,
        &imp.model.with_xi(&xi),
        None,
        Some("tool0"),
        &ExportOptions::default(),
    )
    .unwrap();
    let side = out.side_file.expect("a side file");
    assert!(side.contains("{ name: shoulder_lift_joint, scale: 1.001 }"), "{side}");
    assert!(side.contains("{ name: shoulder_pan_joint, scale: 1 }"), "{side}");
    assert!(out.notes.iter().any(|n| n.contains("gear ratios")));
    // The joints' origins did not change: a gear is not a geometry.
    assert!(out.urdf == text, "{:?}", out.changed);
}

/// Random URDF chains, in the shapes real files take: frames at the same
/// origin, quarter-turn and arbitrary `rpy`, axes along a principal axis
/// or anywhere, fixed, continuous and prismatic joints.
mod random_chains {
    use super::*;
    use proptest::prelude::*;

    #[derive(Clone, Debug)]
    struct J {
        kind: &'static str,
        xyz: [f64; 3],
        rpy: [f64; 3],
        axis: [f64; 3],
    }

    fn triple(r: std::ops::Range<f64>) -> impl Strategy<Value = [f64; 3]> {
        (r.clone(), r.clone(), r).prop_map(|(a, b, c)| [a, b, c])
    }

    fn joint() -> impl Strategy<Value = J> {
        let quarter = (-2i32..=2, -2i32..=2, -2i32..=2)
            .prop_map(|(a, b, c)| [a, b, c].map(|k| f64::from(k) * std::f64::consts::FRAC_PI_2));
        let principal = (0usize..3, any::<bool>()).prop_map(|(i, neg)| {
            let mut a = [0.0; 3];
            a[i] = if neg { -1.0 } else { 1.0 };
            a
        });
        let anywhere = triple(-1.0..1.0).prop_filter("a direction", |a| a.iter().map(|v| v * v).sum::<f64>() > 0.01);
        (
            prop_oneof![Just("revolute"), Just("continuous"), Just("prismatic"), Just("fixed")],
            prop_oneof![Just([0.0; 3]), triple(-0.4..0.4)],
            prop_oneof![Just([0.0; 3]), quarter, triple(-3.1..3.1)],
            prop_oneof![principal, anywhere],
        )
            .prop_map(|(kind, xyz, rpy, axis)| J { kind, xyz, rpy, axis })
    }

    fn urdf_text(joints: &[J]) -> String {
        let mut s = String::from("<robot name=\"random\">\n");
        for i in 0..=joints.len() {
            s.push_str(&format!("  <link name=\"l{i}\"/>\n"));
        }
        let v = |a: &[f64; 3]| format!("{:?} {:?} {:?}", a[0], a[1], a[2]);
        for (i, j) in joints.iter().enumerate() {
            let limit = match j.kind {
                "revolute" => "<limit lower=\"-2\" upper=\"2\" effort=\"1\" velocity=\"1\"/>",
                "prismatic" => "<limit lower=\"-0.2\" upper=\"0.2\" effort=\"1\" velocity=\"1\"/>",
                _ => "",
            };
            s.push_str(&format!(
                "  <joint name=\"j{i}\" type=\"{}\"><parent link=\"l{i}\"/><child link=\"l{}\"/><origin xyz=\"{}\" rpy=\"{}\"/><axis xyz=\"{}\"/>{limit}</joint>\n",
                j.kind,
                i + 1,
                v(&j.xyz),
                v(&j.rpy),
                v(&j.axis)
            ));
        }
        s + "</robot>\n"
    }

    proptest! {
        // A fixed seed: the same 256 chains on every run (CI reproduces a
        // failure); a failure prints its smallest chain.
        #![proptest_config(ProptestConfig {
            cases: 256,
            rng_seed: proptest::test_runner::RngSeed::Fixed(32),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// The imported table is the URDF's FK, its file parses back to the
        /// same table, and a calibrated table exported into the URDF and
        /// imported again is the calibrated FK.
        #[test]
        fn import_and_export_keep_the_fk(joints in proptest::collection::vec(joint(), 1..7), seed in 0u64..1000) {
            prop_assume!(joints.iter().any(|j| j.kind != "fixed"));
            let text = urdf_text(&joints);
            let urdf = Urdf::parse(&text, "random.urdf").unwrap();
            let tip = format!("l{}", joints.len());
            let imp = import(&urdf, Some("l0"), Some(&tip)).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
            let walker = Walker::new(&text, "l0", &tip);
            let worst = max_difference(&imp.model, &walker, seed);
            // The fixtures import to 1e-12 (above); random chains reach
            // 1.4e-11 m, e.g. where two axes pass 6.5 um apart at 32 degrees:
            // the table's conditioning there is not yet understood.
            prop_assert!(worst < 1e-10, "FK differs by {worst:e}\n{text}\n{}", imp.yaml);
            let again = Model::from_yaml_str(&imp.yaml, "random.yaml").unwrap();
            prop_assert_eq!(&again, &imp.model);
            let cal = perturbed(&imp.model, seed);
            let out = export(&urdf, &cal, Some("l0"), Some(&tip), &ExportOptions::default())
                .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
            let back = Urdf::parse(&out.urdf, "out.urdf").unwrap();
            let tool = if back.has_link(&format!("{tip}_tool")) { format!("{tip}_tool") } else { tip.clone() };
            let walker = Walker::new(&out.urdf, "l0", &tool);
            let mut check = cal.clone();
            // Without a world link the base frame stays the model's own.
            check.base = imp.model.base;
            let worst = max_difference(&check, &walker, seed + 1);
            // URDF writes a rotation as roll, pitch, yaw: within a milliradian
            // of pitch 90 degrees, roll and yaw are told apart to eps / cos(pitch)
            // only (2e-12 m seen at 1 mrad); the imported FK above is exact.
            prop_assert!(worst < 1e-10, "exported FK differs by {worst:e}\n{text}\n{}", out.urdf);
        }
    }
}
