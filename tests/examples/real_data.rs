//! Prints the real-data benchmark: every set, every variant, the peer.
//!
//! `cargo run --release -p etalon-tests --example real_data`

use etalon_tests::real::{self, Figures, Variant};

fn mm(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

fn row(set: &str, v: Variant, f: &Result<Figures, String>, extra: impl Fn(&Figures) -> String) {
    match f {
        Ok(f) => println!(
            "| {set} | {} | {} | {} | {} | {} |",
            v.label(),
            f.identified,
            mm(f.fit_rms),
            mm(f.held),
            extra(f)
        ),
        Err(e) => println!("| {set} | {} | failed: {} |", v.label(), e.lines().next().unwrap_or("")),
    }
}

fn main() {
    println!("| set | variant | parameters | fit RMS mm | held-out mm | also |");
    println!("|---|---|---|---|---|---|");
    for v in Variant::ALL {
        row("TIAGo next day, position", v, &real::tiago_next_day(v, false), |f| {
            let inside: Vec<f64> = f
                .per_posture
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != 0 && *i != 4)
                .map(|(_, e)| *e)
                .collect();
            let r = (inside.iter().map(|e| e * e).sum::<f64>() / inside.len() as f64).sqrt();
            format!(
                "60 inside the span {} mm; rows 0, 4: {} / {} mm",
                mm(r),
                mm(f.per_posture[0]),
                mm(f.per_posture[4])
            )
        });
    }
    println!(
        "| TIAGo next day, position | FIGAROH full_params (30) | | | 3.220 | registration only 4.87, offsets 4.23 |"
    );
    for v in Variant::ALL {
        row("TIAGo next day, 6D", v, &real::tiago_next_day(v, true), |f| {
            format!("orientation {:.3} mrad", f.held_rot.unwrap_or(f64::NAN) * 1e3)
        });
    }
    for v in Variant::ALL {
        row("TALOS 5-fold, 6D", v, &real::talos_folds(v), |f| {
            format!("orientation {:.3} mrad", f.held_rot.unwrap_or(f64::NAN) * 1e3)
        });
    }
    println!("| TALOS 5-fold, 6D | FIGAROH k-fold selected | | | 5.390 | registration only 8.09 |");
    for v in Variant::ALL {
        row("positioner 5-fold, 6D (means)", v, &real::positioner(v), |f| {
            format!("orientation {:.3} mrad", f.held_rot.unwrap_or(f64::NAN) * 1e3)
        });
    }
    println!("| positioner, 6D (means) | industrial_calibration (in-sample) | | | 1.740 | 3.23 mrad |");
}
