//! The planning comparison of the README: for each robot and N, the
//! held-out RMS position error against the truth after calibrating on N
//! planned (accuracy criterion), N D-optimal and N random configurations,
//! and on 1.5 N random ones, over 10 seeds of the true robot and the noise.
//!
//! `cargo run --release -p etalon-tests --example plan_table`

use etalon::calibrate::{Settings, Sigmas};
use etalon::methods::classical::{self, Classical};
use etalon::plan::{Criterion, PlanOptions, plan, random_configurations};
use etalon::{Chain, Model, Robot};
use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
use etalon_tests::rng;

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// Held-out RMS position error (m) after calibrating on `configs`, over the
/// seeds (mean square, then the root).
fn achieved(nominal: &Model, configs: &[Vec<f64>], orientation: bool, seeds: std::ops::Range<u64>) -> f64 {
    let n = seeds.end - seeds.start;
    let ms: f64 = seeds
        .map(|seed| {
            let mut r = rng(seed);
            let instrument = instrument_frame(2.0, &mut r);
            let truth = in_instrument_frame(&perturb(nominal, &ErrorLevels::default(), &mut r), &instrument);
            let tc = Chain::new(truth.clone());
            let obs = measure(&tc, &truth.xi(), configs, orientation, NOISE, &mut r);
            let settings = Settings {
                sigma_pos: Some(NOISE.pos),
                sigma_rot: orientation.then_some(NOISE.rot),
                ..Settings::default()
            };
            let options = if orientation {
                Classical::pose()
            } else {
                Classical::position()
            };
            let Ok(cal) = classical::calibrate(&Chain::new(nominal.clone()), &obs, &options, &settings) else {
                return f64::NAN;
            };
            let cc = Chain::new(cal.model.clone());
            let (cp, tp) = (cc.prepare(&cal.model.xi()), tc.prepare(&truth.xi()));
            let test = random_configurations(nominal, 300, &mut r);
            test.iter()
                .map(|q| (cc.pose(&cp, q).pos - tc.pose(&tp, q).pos).norm_squared())
                .sum::<f64>()
                / test.len() as f64
        })
        .sum();
    (ms / n as f64).sqrt()
}

fn main() {
    println!("| robot, method | N | planned (predicted) | D-optimal | random N | random 1.5 N |");
    println!("|---|---|---|---|---|---|");
    for (robot, orientation) in [("puma560", true), ("panda", false), ("stanford", false)] {
        let nominal = etalon_robots::model(robot).expect("bundled");
        let chain = Chain::new(nominal.clone());
        for n in [10usize, 20, 40] {
            let opts = PlanOptions {
                candidates: 2000,
                margin: 5f64.to_radians(),
                orientation,
                noise: NOISE,
                criterion: Criterion::Accuracy,
                seed: 3,
                workspace: None,
            };
            let seeds = 100..110u64;
            let cell = |configs: &[Vec<f64>]| {
                let e = achieved(&nominal, configs, orientation, seeds.clone());
                if e.is_finite() {
                    format!("{:.4}", e * 1e3)
                } else {
                    "fails".to_string()
                }
            };
            let p = match plan(&chain, n, &opts) {
                Ok(p) => p,
                Err(e) => {
                    println!("| {robot} | {n} | {e} | | | |");
                    continue;
                }
            };
            let d = plan(
                &chain,
                n,
                &PlanOptions {
                    criterion: Criterion::D,
                    ..opts
                },
            )
            .expect("plans");
            let random = random_configurations(&nominal, n, &mut rng(99));
            let more = random_configurations(&nominal, n * 3 / 2, &mut rng(99));
            println!(
                "| {robot}, {} | {n} | {} ({:.4}) | {} | {} | {} |",
                if orientation { "pose" } else { "position" },
                cell(&p.configs),
                p.planned[n - 1] * 1e3,
                cell(&d.configs),
                cell(&random),
                cell(&more)
            );
        }
    }
}
