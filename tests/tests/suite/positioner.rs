//! Real data: 205 pose measurements of a two-axis positioner by a 3D sensor
//! (industrial_calibration example data, Apache-2.0; see
//! fixtures/positioner_2axis/). Accuracy computed as that project does:
//! mean |dp| and mean angular distance over all observations.
//!
//! That project's own run reports 1.74 mm and 3.23 mrad (its camera
//! rotation never leaves the identity guess); the noise floor of the data
//! is about 0.4 mm and 0.8 mrad.

use std::path::PathBuf;

use etalon::calibrate::Settings;
use etalon::data::Observations;
use etalon::methods::Method;
use etalon::methods::classical::{self, Classical};
use etalon::workflow::{self, Fit, Request};
use etalon::{Model, Robot};
use etalon_robots::{Positioner2Axis, Shipped};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/positioner_2axis")
        .join(name)
}

fn data() -> Observations {
    Observations::read(&fixture("measurements.csv"), Positioner2Axis.model(), true).expect("the data parse")
}

#[test]
fn the_shipped_robot_is_the_dataset_nominal_model() {
    let shipped = Positioner2Axis.model();
    let nominal = Model::from_file(&fixture("nominal.yaml")).unwrap();
    assert_eq!(shipped.xi(), nominal.xi());
    assert_eq!(data().len(), 205);
}

#[test]
fn beats_the_published_result_out_of_the_box() {
    let obs = data();
    let settings = Settings::default();
    let options = Classical::pose();
    let cal = classical::calibrate(&Positioner2Axis, &obs, &options, &settings).expect("calibrates");
    assert!(cal.accepted(), "{:?}", cal.stop);
    let fit = cal.extra.fit.calibrated;
    println!(
        "in-sample: position {:.4} / {:.4} / {:.4} mm, orientation {:.4} / {:.4} / {:.4} mrad",
        fit.pos_mean * 1e3,
        fit.pos_std * 1e3,
        fit.pos_max * 1e3,
        fit.rot_mean * 1e3,
        fit.rot_std * 1e3,
        fit.rot_max * 1e3
    );
    // The nominal model starts 136 mm and 11 degrees off.
    assert!(cal.extra.fit.nominal.pos_mean > 0.13 && cal.extra.fit.nominal.rot_mean > 0.18);
    assert!(fit.pos_mean <= 0.39e-3, "mean position error {} m", fit.pos_mean);
    assert!(fit.rot_mean <= 0.81e-3, "mean orientation error {} rad", fit.rot_mean);

    // Identifiability: 14 of the 20 geometric directions, plus both gears.
    let id = &cal.identifiability;
    let geometric = id.kept.iter().filter(|&&k| !id.names[k].ends_with(".gear")).count();
    assert_eq!(geometric, 14);
    assert_eq!(id.rank(), 16);
    let dropped: Vec<&str> = id.dropped.iter().map(|d| id.names[d.index].as_str()).collect();
    assert_eq!(
        dropped,
        ["j1.alpha", "j1.d", "j1.theta", "j1.r", "tool.gamma", "tool.b"]
    );
    // The calibrated YAML keeps them at their nominal values, exactly.
    let written = Model::from_yaml_str(&cal.model.to_yaml(&[]), "calibrated.yaml").unwrap();
    let nominal = Positioner2Axis.model();
    for d in &id.dropped {
        let at = nominal.free_params().nth(d.index).unwrap().at;
        assert_eq!(written.value(at), nominal.value(at), "{}", id.names[d.index]);
    }
    // The gear ratio of axis 1 is off by about 0.1 %, clearly (> 10 sigma).
    let k = id.names.iter().position(|n| n == "j1.gear").unwrap();
    let (g, sd) = (cal.xi()[k], cal.std[k].unwrap());
    assert!(
        (g - 1.0).abs() > 10.0 * sd && (g - 1.0).abs() < 0.005,
        "j1.gear {g} +- {sd}"
    );
}

#[test]
fn cross_validation_agrees_with_the_fit() {
    let obs = data();
    let settings = Settings::default();
    let options = Classical::pose();
    let fit = classical::calibrate(&Positioner2Axis, &obs, &options, &settings)
        .unwrap()
        .extra
        .fit
        .calibrated;
    let cv = classical::cross_validate(&Positioner2Axis, &obs, &options, &settings, 5).unwrap();
    println!(
        "5-fold: position {:.4} / {:.4} / {:.4} mm, orientation {:.4} / {:.4} / {:.4} mrad",
        cv.pos_mean * 1e3,
        cv.pos_std * 1e3,
        cv.pos_max * 1e3,
        cv.rot_mean * 1e3,
        cv.rot_std * 1e3,
        cv.rot_max * 1e3
    );
    assert_eq!(cv.n, 205);
    // Each pose predicted by a model that never saw it: within 5 % of the
    // in-sample error (16 parameters from 1230 equations hardly overfit).
    assert!(
        cv.pos_mean >= fit.pos_mean * 0.99 && cv.pos_mean <= fit.pos_mean * 1.05,
        "{} vs {}",
        cv.pos_mean,
        fit.pos_mean
    );
    assert!(
        cv.rot_mean >= fit.rot_mean * 0.99 && cv.rot_mean <= fit.rot_mean * 1.05,
        "{} vs {}",
        cv.rot_mean,
        fit.rot_mean
    );
}

#[test]
fn the_gear_ratios_predict_better_than_unit_ratios() {
    let obs = data();
    let mut fixed_gears = Positioner2Axis.model().clone();
    for p in fixed_gears.params.iter_mut().filter(|p| p.name.ends_with(".gear")) {
        p.fixed = true;
    }
    let chain = etalon::Chain::new(fixed_gears);
    let settings = Settings::default();
    let options = Classical::pose();
    let without = classical::cross_validate(&chain, &obs, &options, &settings, 5).unwrap();
    let with = classical::cross_validate(&Positioner2Axis, &obs, &options, &settings, 5).unwrap();
    assert!(with.pos_mean < without.pos_mean && with.rot_mean < without.rot_mean);
}

/// The command's default, the gear ratios' prior estimated from the data:
/// the data show the gears' errors (significant), the prior moves the
/// estimates by a fraction of a deviation, and nothing gets worse at the
/// README's precision (0.355 mm / 0.751 mrad in-sample, 5-fold 0.361 /
/// 0.758).
#[test]
fn the_default_gear_prior_changes_nothing_that_shows() {
    // What `etalon calibrate --folds 5` does, through the library's workflow.
    let model = Model::from_file(&fixture("nominal.yaml")).unwrap();
    let request = Request {
        folds: Some(5),
        ..Request::new(Method::Pose, fixture("measurements.csv"))
    };
    let outcome = workflow::calibrate(&Shipped, model, &request).unwrap();
    assert!(outcome.accepted() && outcome.generated);
    let Fit::Classical {
        cal,
        gear_prior: Some(g),
        cross_validation: Some((5, cv)),
        ..
    } = &outcome.fit
    else {
        panic!("a pose fit with the gear prior and 5 folds: {:?}", outcome.fit);
    };
    assert!(g.tau > 0.0 && g.p_value < 1e-6, "{g:?}");
    assert!(g.changes_fit() && g.pull < 0.5, "{g:?}");
    let fit = cal.extra.fit.calibrated;
    for (what, e) in [("in-sample", &fit), ("5-fold", cv)] {
        println!(
            "{what}: position {:.4} / {:.4} / {:.4} mm, orientation {:.4} / {:.4} / {:.4} mrad",
            e.pos_mean * 1e3,
            e.pos_std * 1e3,
            e.pos_max * 1e3,
            e.rot_mean * 1e3,
            e.rot_std * 1e3,
            e.rot_max * 1e3
        );
    }
    assert!(fit.pos_mean < 0.3555e-3 && fit.rot_mean < 0.7515e-3, "{fit:?}");
    assert!(cv.pos_mean < 0.3615e-3 && cv.rot_mean < 0.7585e-3, "{cv:?}");
}
