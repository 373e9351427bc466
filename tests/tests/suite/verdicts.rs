//! Verdicts on data that real robots produce and clean simulations do not:
//! a fit that converged to the right robot is accepted, however far a
//! parameter moved in a direction the data cannot see; a unit mistake is
//! still caught and named as one.

use etalon::methods::classical::{self, Classical, Sigmas};
use etalon::model::{Model, ParamKind, ParamRef};
use etalon::{Chain, Robot, calibrate::Settings};
use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
use etalon_tests::rng;

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// Measurements of `truth` (already in the instrument frame) at `n` random
/// configurations.
fn measured(truth: &Model, n: usize, orientation: bool, seed: u64) -> etalon::data::Observations {
    let mut r = rng(seed);
    let configs = etalon::plan::random_configurations(truth, n, &mut r);
    measure(
        &Chain::new(truth.clone()),
        &truth.xi(),
        &configs,
        orientation,
        NOISE,
        &mut r,
    )
}

/// The nominal robot perturbed by ~1 mm / 0.1 degree and seen from a tracker
/// 2 m away, with `edit` applied to the truth.
fn truth_of(nominal: &Model, seed: u64, edit: impl Fn(&mut Model)) -> Model {
    let mut r = rng(seed);
    let instrument = instrument_frame(2.0, &mut r);
    let mut truth = perturb(nominal, &ErrorLevels::default(), &mut r);
    edit(&mut truth);
    in_instrument_frame(&truth, &instrument)
}

fn value(m: &Model, name: &str) -> f64 {
    let p = m.params.iter().find(|p| p.name == name).expect(name);
    m.value(p.at)
}

/// A marker body mounted with an unknown yaw of 200 degrees about the last
/// axis: the data cannot tell the tool's yaw from the last joint offset, so
/// wherever the fit puts it the robot is the right one, and the written
/// offset is within half a turn of the table.
#[test]
fn an_unknown_marker_yaw_is_accepted_and_written_within_half_a_turn() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let yaw = 200f64.to_radians();
    let truth = truth_of(&nominal, 7, |m| {
        let g = m.value(ParamRef::Tool(ParamKind::Yaw));
        m.set_value(ParamRef::Tool(ParamKind::Yaw), g + yaw);
    });
    let obs = measured(&truth, 40, true, 8);
    let cal = classical::calibrate(
        &Chain::new(nominal.clone()),
        &obs,
        &Classical::pose(),
        &Settings::default(),
    )
    .expect("calibration runs");
    assert!(cal.stop.converged(), "{:?}", cal.stop);
    assert!(cal.accepted(), "{:?}", cal.warning);
    assert!(
        cal.extra.fit.calibrated.pos_rms < 0.2e-3,
        "{:?}",
        cal.extra.fit.calibrated
    );
    for name in ["j6.theta", "tool.yaw"] {
        let moved = value(&cal.model, name) - value(&nominal, name);
        assert!(moved.abs() <= std::f64::consts::PI, "{name} moved {moved} rad");
    }
}

/// A prismatic first axis (a linear rail under an arm) whose line is 0.16 m
/// from where the table puts it: only the base the tracker sees moves (the
/// base absorbs the first joint's length, so this held before the judgement
/// in identifiable form too; it guards the case).
#[test]
fn the_line_of_a_prismatic_first_axis_is_not_a_verdict() {
    let nominal = Model::from_yaml_str(
        "name: rail_arm\nunits: { length: m, angle: deg }\njoints:\n  - { sigma: 1, alpha: 0, d: 0, theta: 0, r: 0, limits: [0, 1.5] }\n  - { sigma: 0, alpha: 90, d: 0.1, theta: 0, r: 0.3, limits: [-170, 170] }\n  - { sigma: 0, alpha: 0, d: 0.5, theta: 90, r: 0, limits: [-120, 120] }\n  - { sigma: 0, alpha: 0, d: 0.45, theta: 0, r: 0, limits: [-150, 150] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0.3, limits: [-180, 180] }\ntool: { r: 0.12, d: 0.03 }\n",
        "rail_arm.yaml",
    )
    .unwrap();
    let truth = truth_of(&nominal, 11, |m| {
        m.set_value(ParamRef::Joint(0, ParamKind::D), -0.164);
    });
    let obs = measured(&truth, 40, true, 12);
    let robot = Chain::new(nominal.clone());
    let cal = classical::calibrate(&robot, &obs, &Classical::pose(), &Settings::default()).expect("calibration runs");
    assert!(cal.stop.converged(), "{:?}", cal.stop);
    assert!(cal.accepted(), "{:?}", cal.warning);
    assert!(
        cal.extra.fit.calibrated.pos_rms < 0.2e-3,
        "{:?}",
        cal.extra.fit.calibrated
    );
}

/// Lengths in millimetres read as metres: still refused, and named as a
/// unit mistake.
#[test]
fn a_unit_mistake_is_still_refused_and_named() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let truth = truth_of(&nominal, 3, |_| {});
    let mut obs = measured(&truth, 40, false, 4);
    for p in &mut obs.pos {
        *p *= 1000.0;
    }
    let options = Classical {
        orientation: false,
        ..Classical::pose()
    };
    let cal = classical::calibrate(&Chain::new(nominal), &obs, &options, &Settings::default());
    match cal {
        Ok(cal) => {
            assert!(!cal.accepted());
            let w = cal.warning.clone().unwrap_or_default();
            assert!(w.contains("mm against m"), "{w}");
        }
        Err(e) => assert!(e.to_string().contains("units"), "{e}"),
    }
}

/// The generated code agrees: the accepted marker-yaw fit runs the same on a
/// shipped robot's compiled type.
#[test]
fn the_verdict_does_not_depend_on_the_kinematics() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let truth = truth_of(&nominal, 7, |m| {
        let g = m.value(ParamRef::Tool(ParamKind::Yaw));
        m.set_value(ParamRef::Tool(ParamKind::Yaw), g + 1.3);
    });
    let obs = measured(&truth, 40, true, 8);
    let compiled = etalon_robots::Kinematics::load(nominal.clone());
    assert!(compiled.is_generated());
    let a = classical::calibrate(&compiled, &obs, &Classical::pose(), &Settings::default()).unwrap();
    let b = classical::calibrate(&Chain::new(nominal), &obs, &Classical::pose(), &Settings::default()).unwrap();
    assert_eq!(a.accepted(), b.accepted());
    assert!(a.accepted(), "{:?}", a.warning);
    let at = |m: &Model| {
        let c = Chain::new(m.clone());
        c.pose(&c.prepare(&m.xi()), &obs.q[0]).pos
    };
    let dxi = a
        .model
        .xi()
        .iter()
        .zip(b.model.xi())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let dp = (at(&a.model) - at(&b.model)).norm();
    assert!(dxi < 1e-6 && dp < 1e-9, "{dxi} {dp}");
}

/// A marker at an unknown offset (120 mm out, 40 mm sideways; the robot file
/// says zero) measured for position only: the start registers the marker's
/// offset with the base, so the "nominal, registered" line compares the
/// nominal table fairly (millimetres, not the 120 mm of the marker), and the
/// fit is accepted.
#[test]
fn a_marker_at_an_unknown_offset_is_registered_from_positions() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let truth = truth_of(&nominal, 11, |m| {
        let d = m.value(ParamRef::Tool(ParamKind::X));
        let r = m.value(ParamRef::Tool(ParamKind::Z));
        m.set_value(ParamRef::Tool(ParamKind::X), d + 0.04);
        m.set_value(ParamRef::Tool(ParamKind::Z), r + 0.12);
    });
    let obs = measured(&truth, 40, false, 12);
    let cal = classical::calibrate(
        &Chain::new(nominal.clone()),
        &obs,
        &Classical::position(),
        &Settings::default(),
    )
    .expect("calibration runs");
    println!(
        "marker offset: nominal {:.2} mm, registered {:.3} mm, calibrated {:.4} mm RMS",
        cal.extra.fit.nominal.pos_rms * 1e3,
        cal.extra.fit.initial.pos_rms * 1e3,
        cal.extra.fit.calibrated.pos_rms * 1e3
    );
    assert!(cal.extra.registration.tool_registered, "{:?}", cal.extra.registration);
    assert!(
        cal.extra.fit.initial.pos_rms < 0.01,
        "registered start {:?}",
        cal.extra.fit.initial
    );
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    assert!(
        cal.extra.fit.calibrated.pos_rms < 0.2e-3,
        "{:?}",
        cal.extra.fit.calibrated
    );
}
