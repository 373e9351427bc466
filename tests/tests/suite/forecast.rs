//! A calibrated robot file's forecast (`uncertainty:`): the predicted
//! position deviation of new configurations, and the flag on those beyond
//! what the calibration measured (docs/methods.md, "Where a calibration
//! extrapolates"). The flag must be true both ways: quiet where new
//! configurations are like the measured ones, raised where they are not.

use etalon::calibrate::{Forecast, Sigmas};
use etalon::data::Observations;
use etalon::methods::Method;
use etalon::workflow::{self, Interpreted, Request};
use etalon::{Chain, Model, Robot};
use etalon_tests::real::{TiagoSplit, Variant};

/// The calibrated file of `nominal` measured (pose, 0.05 mm, 0.01 deg) at
/// `configs`, as `etalon calibrate --out` writes it, read back.
fn calibrated(nominal: &Model, configs: &[Vec<f64>], seed: u64, name: &str) -> Model {
    let mut r = etalon_tests::rng(seed);
    let truth = etalon_sim::perturb(nominal, &etalon_sim::ErrorLevels::default(), &mut r);
    let noise = Sigmas {
        pos: 0.05e-3,
        rot: 0.01f64.to_radians(),
    };
    let obs = etalon_sim::measure(&Chain::new(truth.clone()), &truth.xi(), configs, true, noise, &mut r);
    let dir = std::env::temp_dir().join(format!("etalon-forecast-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join("data.csv");
    std::fs::write(&data, Observations::to_csv(&obs, nominal)).unwrap();
    let o = workflow::calibrate(&Interpreted, nominal.clone(), &Request::new(Method::Pose, &data)).unwrap();
    assert!(o.accepted(), "{}", o.text());
    let _ = std::fs::remove_dir_all(&dir);
    Model::from_yaml_str(&o.robot_yaml(), "cal.yaml").expect("the written file reads back")
}

/// The share of `configs` the calibrated file flags.
fn flagged(cal: &Model, configs: &[Vec<f64>]) -> f64 {
    let f = Forecast::of(cal).expect("a calibrated file carries its uncertainty");
    let std = f.std(&Chain::new(cal.clone()), &cal.xi(), configs);
    std.iter().filter(|&&s| f.beyond(s)).count() as f64 / configs.len() as f64
}

#[test]
fn quiet_within_the_measured_workspace_raised_outside_it() {
    let puma = etalon_robots::model("puma560").unwrap();
    let mut r = etalon_tests::rng(11);
    // Measured over the whole workspace: new configurations there are like
    // the measured ones.
    let all = etalon_sim::random_configurations(&puma, 50, &mut r);
    let cal = calibrated(&puma, &all, 1, "whole");
    let new = etalon_sim::random_configurations(&puma, 2000, &mut r);
    let quiet = flagged(&cal, &new);
    assert!(
        quiet <= 0.01,
        "{:.1} % of new configurations in the measured workspace flagged",
        quiet * 100.0
    );
    // Measured within a tenth of each joint's range about its middle: most
    // of the workspace is beyond what was measured.
    let mut small = puma.clone();
    for j in &mut small.joints {
        if let Some((lo, hi)) = j.limits {
            let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 20.0);
            j.limits = Some((mid - half, mid + half));
        }
    }
    let near = etalon_sim::random_configurations(&small, 50, &mut r);
    let cal = calibrated(&puma, &near, 2, "near");
    let raised = flagged(&cal, &new);
    assert!(raised >= 0.5, "only {:.1} % of the workspace flagged", raised * 100.0);
    assert!(flagged(&cal, &etalon_sim::random_configurations(&small, 500, &mut r)) <= 0.01);
}

/// TIAGo's next day: the two postures outside what the fitted day spanned
/// (rows 0 and 4, where the next-day error is 15 and 24 mm) are flagged,
/// and hardly any other.
#[test]
fn tiago_postures_beyond_the_fitted_day_are_flagged() {
    let split = TiagoSplit::new(Variant::Default, false).unwrap();
    let o = workflow::calibrate(
        &Interpreted,
        split.model.clone(),
        &Request::new(Method::Position, &split.fit_data),
    )
    .unwrap();
    let cal = Model::from_yaml_str(&o.robot_yaml(), "cal.yaml").unwrap();
    let f = Forecast::of(&cal).unwrap();
    let q = split.next.0.readings(&cal).unwrap();
    let std = f.std(&Chain::new(cal.clone()), &cal.xi(), &q);
    let beyond: Vec<usize> = (0..q.len()).filter(|&i| f.beyond(std[i])).collect();
    assert!(beyond.contains(&0) && beyond.contains(&4), "flagged {beyond:?}");
    assert!(beyond.len() <= 3, "flagged {beyond:?}");
    // What is flagged is where the error is.
    let [_, (err, _)] = split.errors(&cal).unwrap();
    let mean = |rows: &mut dyn Iterator<Item = usize>| {
        let v: Vec<f64> = rows.map(|i| err[i]).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (out, inside) = (
        mean(&mut beyond.iter().copied()),
        mean(&mut (0..q.len()).filter(|i| !beyond.contains(i))),
    );
    assert!(
        out > 4.0 * inside,
        "flagged {:.2} mm, others {:.2} mm",
        out * 1e3,
        inside * 1e3
    );
    // The prediction at the fitted day's postures stays within the flag.
    let fitted = split.fit.0.readings(&cal).unwrap();
    let at = f.std(&Chain::new(cal.clone()), &cal.xi(), &fitted);
    assert!(at.iter().all(|&s| !f.beyond(s)));
    assert!(cal.n_free() > 0 && Chain::new(cal.clone()).n_params() == cal.n_free());
}
