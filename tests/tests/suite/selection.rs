//! Model selection (`etalon::select`): on few position-only poses of a
//! 7-axis arm with gears free, the cross-validated choice predicts new poses
//! at least as well as the better of "every identifiable parameter" and
//! "gears fixed".

use etalon::calibrate::{Settings, Sigmas};
use etalon::methods::classical::{self, Classical};
use etalon::model::{ParamKind, ParamRef};
use etalon::plan::random_configurations;
use etalon::{Chain, Model, Robot};
use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
use etalon_tests::rng;

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// Held-out RMS position error (m) of `fitted` against `truth` on new
/// configurations, both in the instrument's frame.
fn held_out(fitted: &Model, truth: &Chain, test: &[Vec<f64>]) -> f64 {
    let f = Chain::new(fitted.clone());
    let (pf, pt) = (f.prepare(&fitted.xi()), truth.prepare(&truth.model().xi()));
    (test
        .iter()
        .map(|q| (f.pose(&pf, q).pos - truth.pose(&pt, q).pos).norm_squared())
        .sum::<f64>()
        / test.len() as f64)
        .sqrt()
}

/// (all identifiable, gears fixed, selected) held-out errors for one seed:
/// `poses` random position-only poses of `robot`, ~1 mm / ~0.1 degree
/// errors, gear errors of relative size `gear`, noise `noise` (m).
fn errors(robot: &str, poses: usize, noise: f64, gear: f64, seed: u64) -> (f64, f64, f64, etalon::select::Selection) {
    let nominal = etalon_robots::model(robot).unwrap();
    let mut r = rng(seed);
    let instrument = instrument_frame(2.0, &mut r);
    let levels = ErrorLevels {
        gear,
        ..ErrorLevels::default()
    };
    let truth = in_instrument_frame(&perturb(&nominal, &levels, &mut r), &instrument);
    let tc = Chain::new(truth.clone());
    let configs = random_configurations(&nominal, poses, &mut r);
    let obs = measure(
        &tc,
        &truth.xi(),
        &configs,
        false,
        Sigmas { pos: noise, ..NOISE },
        &mut r,
    );
    let test = random_configurations(&nominal, 300, &mut r);
    let settings = Settings::default();
    let options = Classical::position();
    let fit = |m: &Model| {
        let cal = classical::calibrate(&Chain::new(m.clone()), &obs, &options, &settings).expect("calibrates");
        held_out(&cal.model, &tc, &test)
    };
    let all = fit(&nominal);
    let mut geared = nominal.clone();
    for p in geared.params.iter_mut() {
        if matches!(p.at, ParamRef::Joint(_, ParamKind::Gear)) {
            p.fixed = true;
        }
    }
    let gears_fixed = fit(&geared);
    let sel = etalon::select::select(&Chain::new(nominal.clone()), &obs, &options, &settings, 5).expect("selects");
    let selected = fit(&sel.restrict(&nominal));
    (all, gears_fixed, selected, sel)
}

/// 20 position-only poses of a Panda with 0.5 mm noise (motion capture),
/// gears free: when the true gears are 1, fitting them only fits noise
/// (all identifiable is the worse end); with 0.1 % gear errors, holding them
/// costs (gears fixed is the worse end). Over 6 seeds each, the selection
/// stays within 10 % of the better end and clear of the worse one (20
/// seeds, in the note: 0.940 mm against 0.868 / 1.087 with true gears 1,
/// 1.216 against 1.182 / 1.709 with 0.1 % errors).
#[test]
fn selection_stays_near_the_better_end_on_few_position_poses() {
    for gear in [0.0, 1e-3] {
        let (mut a, mut g, mut s) = (0.0, 0.0, 0.0);
        let seeds = 6;
        for seed in 1..=seeds {
            let (all, gears, sel, selection) = errors("panda", 20, 0.5e-3, gear, seed);
            println!(
                "gear errors {gear}, seed {seed}: all {:.4} mm, gears fixed {:.4} mm, selected {:.4} mm (held: {:?})",
                all * 1e3,
                gears * 1e3,
                sel * 1e3,
                selection.held()
            );
            a += all * all;
            g += gears * gears;
            s += sel * sel;
        }
        let n = seeds as f64;
        let (a, g, s) = ((a / n).sqrt(), (g / n).sqrt(), (s / n).sqrt());
        println!(
            "gear errors {gear}, RMS over {seeds} seeds: all {:.4} mm, gears fixed {:.4} mm, selected {:.4} mm",
            a * 1e3,
            g * 1e3,
            s * 1e3
        );
        assert!(
            s <= 1.1 * a.min(g),
            "gear errors {gear}: selected {s}, all {a}, gears fixed {g}"
        );
        assert!(
            s < 0.95 * a.max(g),
            "gear errors {gear}: selected {s}, all {a}, gears fixed {g}"
        );
    }
}

/// Where every identifiable parameter predicts best (0.05 mm noise, 25
/// poses, 0.1 % gear errors), the selection holds nothing it should not:
/// within 5 % of it.
#[test]
fn selection_keeps_what_the_data_support() {
    let (mut a, mut s) = (0.0, 0.0);
    for seed in 1..=4 {
        let (all, _, sel, _) = errors("panda", 25, NOISE.pos, 1e-3, seed);
        a += all * all;
        s += sel * sel;
    }
    assert!(
        s.sqrt() <= 1.05 * a.sqrt(),
        "selected {} m, all {} m",
        (s / 4.0).sqrt(),
        (a / 4.0).sqrt()
    );
}
