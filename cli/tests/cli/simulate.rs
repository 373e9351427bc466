//! `etalon simulate`: what it says it simulated, measuring a given plan.

use crate::common::{etalon, fails_with, text, tmp};

#[test]
fn simulate_says_what_it_simulated_with() {
    let d = tmp("said");
    for (method, said) in [
        ("ball", "(play 0.00001 m)"),
        ("self", "(play 0.00001 m, 0.002 deg)"),
        ("position", "(noise 0.00005 m)"),
        ("pose", "(noise 0.00005 m, 0.01 deg)"),
    ] {
        let o = etalon(
            &[
                "simulate", "--robot", "puma560", "--method", method, "--poses", "24", "--out", "s.csv",
            ],
            &d,
        );
        assert!(o.status.success(), "{method}: {}", text(&o));
        assert!(text(&o).contains(said), "{method}: expected `{said}` in {}", text(&o));
    }
}

#[test]
fn simulate_measures_a_given_plan() {
    let d = tmp("qfile");
    std::fs::write(
        d.join("plan.csv"),
        "q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n-40,-50,35,-30,60,10\n60,-20,10,45,-35,30\n",
    )
    .unwrap();
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--q-file", "plan.csv", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("simulated 3 pose measurements"), "{}", text(&o));
    let csv = std::fs::read_to_string(d.join("d.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    // The readings are the plan's.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let q2 = header.iter().position(|h| *h == "q2").unwrap();
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row[q2].parse::<f64>().unwrap(), -50.0);
    fails_with(
        &[
            "simulate", "--robot", "puma560", "--method", "self", "--q-file", "plan.csv", "--out", "b.csv",
        ],
        &d,
        2,
        "--q-file measures given configurations",
    );
    std::fs::write(d.join("short.csv"), "q1,q2\n1,2\n").unwrap();
    fails_with(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--q-file",
            "short.csv",
            "--out",
            "s.csv",
        ],
        &d,
        2,
        "q3",
    );
}
