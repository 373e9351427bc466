//! `etalon demo`: bundled robots simulated and calibrated by every method.

use clap::Args;
use etalon::model::Unit;

use crate::{Result, progress};

#[derive(Args)]
pub(crate) struct DemoArgs {
    /// Random seed.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
}

pub(crate) fn run(a: DemoArgs) -> Result<()> {
    outln!(
        "etalon demo: bundled robots with ~1 mm and ~0.1 deg errors; classical methods measured by a tracker 2 m away"
    );
    outln!(
        "and rotated (noise 0.05 mm, 0.01 deg, 50 poses); ball, plane and self-calibration from contacts and dockings;"
    );
    outln!("200 held-out poses compared with the truth.\n");
    let mut rows = Vec::new();
    for (i, s) in etalon_sim::demo::scenarios().iter().enumerate() {
        progress(&format!("{} / {}", s.robot, s.method));
        let o = etalon_sim::demo::run(s, a.seed + i as u64)?;
        let cal = &o.calibration;
        let (before, after, max) = o.holdout_truth;
        let (z, zname) = etalon_sim::oracle::worst(&o.z_scores());
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9.4} {:<21} {:>8.1} ms{}",
            s.robot,
            s.method.name(),
            s.poses,
            cal.identifiability.rank(),
            cal.names.len(),
            before * 1e3,
            after * 1e3,
            max * 1e3,
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            verdict(cal)
        ));
        if i == 1 {
            outln!(
                "Recovered parameters of {} ({}), against the truth in identifiable form:",
                s.robot,
                s.method
            );
            outln!(
                "  {:<12} {:>12} {:>12} {:>12} {:>10} {:>7}",
                "parameter",
                "nominal",
                "truth",
                "estimate",
                "std",
                "z"
            );
            for (name, zv) in o.z_scores().iter().filter(|(n, _)| n.starts_with('j')).take(14) {
                let k = cal.names.iter().position(|x| x == name).expect("a free parameter");
                let p = cal.model.free_params().nth(k).expect("free");
                let f = |v: f64| {
                    if p.unit() == Unit::Angle {
                        v.to_degrees()
                    } else if p.unit() == Unit::Length {
                        v * 1e3
                    } else {
                        v
                    }
                };
                let unit = match p.unit() {
                    Unit::Angle => "deg",
                    Unit::Length => "mm",
                    Unit::Ratio => "",
                };
                outln!(
                    "  {:<12} {:>12.5} {:>12.5} {:>12.5} {:>10.2e} {:>7.2} {unit}",
                    name,
                    f(cal.nominal[k]),
                    f(o.truth_identifiable[k]),
                    f(cal.estimate[k]),
                    f(cal.std[k].unwrap_or(f64::NAN)),
                    zv
                );
            }
            outln!("  ... ({} identified parameters in all)\n", cal.identifiability.rank());
        }
    }
    for (i, (robot, method)) in etalon_sim::demo::constrained_scenarios().into_iter().enumerate() {
        progress(&format!("{robot} / {method}"));
        let o = etalon_sim::demo::run_constrained(robot, method, a.seed + 100 + i as u64)?;
        let cal = &o.calibration;
        let (z, zname) = etalon_sim::oracle::worst(&o.z_scores());
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9} {:<21} {:>8.1} ms{}",
            robot,
            method.name(),
            o.rows,
            cal.identifiability.rank(),
            cal.names.len(),
            o.holdout.0 * 1e3,
            o.holdout.1 * 1e3,
            "-",
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            verdict(cal)
        ));
    }
    for (i, (robot, mounting)) in [
        ("puma560", etalon::methods::vision::Mounting::Fixed),
        ("puma560", etalon::methods::vision::Mounting::OnRobot),
    ]
    .into_iter()
    .enumerate()
    {
        progress(&format!("{robot} / vision {mounting:?}"));
        let o = etalon_sim::demo::run_vision(robot, mounting, a.seed + 200 + i as u64, 0.2)?;
        let cal = &o.calibration;
        let k = etalon::methods::vision::intrinsics(cal);
        let worst_k = (0..4)
            .map(|j| ((k[j] - etalon_sim::scenes::VISION_TRUE_K[j]) / etalon_sim::scenes::VISION_TRUE_K[j]).abs())
            .fold(0.0, f64::max);
        let (z, zname) = etalon_sim::oracle::worst(&o.z_scores());
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9} {:<21} {:>8.1} ms  K {:.2} %{}",
            robot,
            if mounting == etalon::methods::vision::Mounting::Fixed {
                "vision-f"
            } else {
                "vision-r"
            },
            o.poses,
            cal.identifiability.rank(),
            cal.names.len(),
            o.holdout.0 * 1e3,
            o.holdout.1 * 1e3,
            "-",
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            worst_k * 100.0,
            verdict(cal)
        ));
    }
    outln!("Held-out position error against the truth (mm):");
    outln!(
        "  {:<10} {:<9} {:>5} {:>10} {:>10} {:>10} {:>9} {:<21} {:>11}",
        "robot",
        "method",
        "poses",
        "identified",
        "before RMS",
        "after RMS",
        "after max",
        "worst |z|",
        "time"
    );
    for r in rows {
        outln!("{r}");
    }
    outln!(
        "\n'before' is the nominal robot with its base registered on the tracker (for the other methods: aligned on\nwhat they can see); |z| is |estimate - truth| / std over the identified unknowns, the truth in identifiable\nform; K is the worst of fx, fy, cx, cy against the true camera."
    );
    Ok(())
}

/// Nothing for a usable fit; otherwise what is wrong with it.
fn verdict<X>(cal: &etalon::calibrate::Calibration<X>) -> &'static str {
    if !cal.stop.converged() {
        "  NOT CONVERGED"
    } else if cal.warning.is_some() {
        "  WARNING"
    } else {
        ""
    }
}
