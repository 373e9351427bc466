//! The planning comparison of the README: for each robot and N, the
//! held-out RMS position error against the truth after calibrating on N
//! planned (accuracy criterion), N D-optimal and N random configurations,
//! and on 1.5 N random ones, over the seeds of the true robot and the noise
//! (40, or `SEEDS`; the README's table 200). Random configurations (within
//! the limits less the plan's margin) and images are drawn anew for each
//! seed (the mean over random designs). The
//! D-optimal designs are selections from the candidates (not moved off
//! them), the peer method the issue compares with.
//!
//! `SEEDS=200 cargo run --release -p etalon-tests --example plan_table
//! [robot ...]` (all rows without names; `panda_rail` is a Panda on a
//! vertical prismatic lift, a 7-axis arm with a prismatic joint; `camera`
//! and `fixed_camera` are PUMA vision rows, an 8 x 6 board seen by a camera
//! on the flange or by a fixed camera, 0.2 px; `BOUND=1` prints, for the
//! classical rows, the bound no N of the candidates predict below).

use etalon::calibrate::Sigmas;
use etalon::plan::{Criterion, PlanOptions, plan, random_within_margin};
use etalon::{Chain, Model};
use etalon_tests::{held_out_error, rng};

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// The seeds of the true robot and the noise: 40, or `SEEDS` (a mean
/// square over 40 seeds is known to ~10 %; 200 to ~4 %).
fn seeds() -> std::ops::Range<u64> {
    let n: u64 = std::env::var("SEEDS").ok().and_then(|v| v.parse().ok()).unwrap_or(40);
    100..100 + n
}

/// Held-out RMS position error (m) after calibrating on `configs(seed)`,
/// over the seeds (mean square, then the root); NaN where a calibration
/// fails.
fn achieved(
    nominal: &Model,
    configs: &dyn Fn(u64) -> Vec<Vec<f64>>,
    orientation: bool,
    seeds: std::ops::Range<u64>,
) -> f64 {
    let n = (seeds.end - seeds.start) as f64;
    let ms: f64 = seeds
        .map(|seed| held_out_error(nominal, &configs(seed), orientation, NOISE, seed).map_or(f64::NAN, |e| e * e))
        .sum();
    (ms / n).sqrt()
}

/// A Panda on a vertical lift of 0.4 m travel (a prismatic first axis, as a
/// mobile manipulator's torso).
fn panda_rail() -> Model {
    let (_, yaml) = etalon_robots::ROBOTS
        .iter()
        .find(|(n, _)| *n == "panda")
        .expect("bundled");
    let lifted = yaml.replacen("name: panda\n", "name: panda_rail\n", 1).replacen(
        "joints:\n",
        "joints:\n  - { sigma: 1, alpha: 0, d: 0, theta: 0, r: 0.2, limits: [0, 0.4] }\n",
        1,
    );
    Model::from_yaml_str(&lifted, "panda_rail.yaml").expect("a valid robot")
}

/// The vision rows: planned, D-optimal (1,000 candidates), random N and
/// 1.5 N images, held-out RMS over 40 seeds.
fn vision_rows(name: &str, mounting: etalon::methods::vision::Mounting) {
    let scene = etalon_tests::vision_plan_scene("puma560", mounting);
    let chain = Chain::new(scene.nominal.clone());
    let seeds = seeds();
    for n in [10usize, 20, 40] {
        let opts = PlanOptions {
            candidates: 1000,
            seed: 3,
            ..PlanOptions::default()
        };
        let cell = |configs: Option<&[Vec<f64>]>, random: usize| {
            let ms: Option<f64> = seeds
                .clone()
                .map(|s| {
                    etalon_tests::vision_held_out_error(&scene, configs, random, s)
                        .ok()
                        .map(|e| e * e)
                })
                .sum();
            ms.map_or("fails".to_string(), |v| {
                format!("{:.4}", (v / seeds.clone().count() as f64).sqrt() * 1e3)
            })
        };
        let p = etalon::plan::plan_vision(&chain, n, &scene.setup_guess, 0.2, &opts).expect("plans");
        let d = etalon::plan::plan_vision(
            &chain,
            n,
            &scene.setup_guess,
            0.2,
            &PlanOptions {
                criterion: Criterion::D,
                refine: false,
                ..opts
            },
        )
        .expect("plans");
        println!(
            "| puma560, {name} | {n} | {} ({:.4}) | {} ({:.4}) | {} | {} |",
            cell(Some(&p.configs), 0),
            p.planned[n - 1] * 1e3,
            cell(Some(&d.configs), 0),
            d.planned[n - 1] * 1e3,
            cell(None, n),
            cell(None, n * 3 / 2)
        );
    }
}

fn main() {
    let only: Vec<String> = std::env::args().skip(1).collect();
    println!("| robot, method | N | planned (predicted) | D-optimal (predicted) | random N | random 1.5 N |");
    println!("|---|---|---|---|---|---|");
    let rows = [
        ("puma560", true),
        ("panda", false),
        ("stanford", false),
        ("panda_rail", false),
    ];
    for (robot, orientation) in rows
        .into_iter()
        .filter(|(r, _)| only.is_empty() || only.iter().any(|o| o == r))
    {
        let nominal = match robot {
            "panda_rail" => panda_rail(),
            _ => etalon_robots::model(robot).expect("bundled"),
        };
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
                sight: None,
                refine: true,
                bound: std::env::var("BOUND").is_ok(),
            };
            let seeds = seeds();
            let cell = |configs: &dyn Fn(u64) -> Vec<Vec<f64>>| {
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
                    refine: false,
                    ..opts
                },
            )
            .expect("plans");
            if let Some(b) = p.bound {
                let m = n * 3 / 2;
                eprintln!(
                    "{robot} {n}: no {n} candidates predict below {:.4} mm; planned {:.4}; {m} random predict {:.4}",
                    b * 1e3,
                    p.planned[n - 1] * 1e3,
                    p.random.get(m - 1).map_or(f64::NAN, |v| v * 1e3)
                );
                continue;
            }
            // Random configurations drawn anew for each seed, as the
            // simulator draws the vision rows' images (the mean over random
            // designs, not one draw's luck), within the limits less the
            // plan's margin (what the plan could choose from).
            let model = &nominal;
            let random = |count: usize| {
                move |seed: u64| {
                    random_within_margin(model, opts.margin, count, &mut rng(seed + 1000)).expect("the margin fits")
                }
            };
            println!(
                "| {robot}, {} | {n} | {} ({:.4}) | {} ({:.4}) | {} | {} |",
                if orientation { "pose" } else { "position" },
                cell(&|_| p.configs.clone()),
                p.planned[n - 1] * 1e3,
                cell(&|_| d.configs.clone()),
                d.planned[n - 1] * 1e3,
                cell(&random(n)),
                cell(&random(n * 3 / 2))
            );
        }
    }
    use etalon::methods::vision::Mounting;
    for (name, mounting) in [("camera", Mounting::OnRobot), ("fixed_camera", Mounting::Fixed)] {
        if only.is_empty() || only.iter().any(|o| o == name) {
            vision_rows(
                if mounting == Mounting::OnRobot {
                    "vision, camera on the robot"
                } else {
                    "vision, fixed camera"
                },
                mounting,
            );
        }
    }
}
