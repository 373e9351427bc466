//! `etalon demo`: every method on the bundled robots, against the truth.

use crate::common::{etalon, text};

#[test]
fn demo_runs_with_no_argument() {
    let o = etalon(&["demo"], &std::env::temp_dir());
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    // The final table: every case calibrated far below its nominal error,
    // to the accuracy its instrument allows, with estimates within a few
    // of their deviations of the truth.
    let table = t
        .split_once("Held-out position error against the truth (mm):")
        .expect("the demo's table")
        .1;
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect();
    let cases: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[1])).collect();
    assert_eq!(
        cases,
        [
            ("puma560", "position"),
            ("puma560", "pose"),
            ("panda", "pose"),
            ("stanford", "position"),
            ("puma560", "ball"),
            ("puma560", "plane"),
            ("puma560", "self"),
            ("panda", "self"),
            ("puma560", "vision-f"),
            ("puma560", "vision-r"),
        ],
        "{table}"
    );
    for r in &rows {
        let number = |i: usize| -> f64 { r[i].parse().unwrap_or_else(|_| panic!("column {i} of {r:?}")) };
        let (identified, of) = r[3].split_once('/').expect("identified/of");
        let (identified, of): (usize, usize) = (identified.parse().unwrap(), of.parse().unwrap());
        let (before, after) = (number(4), number(5));
        let worst_z = number(7);
        // Instruments: a tracker 0.05 mm, contacts 0.01 mm, a camera 0.2 px.
        let limit = match r[1] {
            "position" | "pose" => 0.08,
            "ball" | "plane" | "self" => 0.03,
            _ => 1.0,
        };
        assert!(identified > of / 2 && identified <= of, "{r:?}");
        assert!((1.0..30.0).contains(&before), "{r:?}: nominal error {before} mm");
        assert!(after < limit && after < before / 5.0, "{r:?}: calibrated {after} mm");
        assert!(worst_z < 4.5, "{r:?}: an estimate {worst_z} deviations from the truth");
    }
}
