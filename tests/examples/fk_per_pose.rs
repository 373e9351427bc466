//! The library's own per-pose FK time on 100,000 PUMA 560 configurations,
//! through `etalon_robots::Kinematics` (what the command and the Python
//! package run) into one buffer of 4 x 4 poses: the figure
//! `python/bench/fk.py` is held to (interleave the two, one machine).
//!
//! ```text
//! cargo run --release -p etalon-tests --example fk_per_pose
//! ```

use std::time::Instant;

use etalon::Robot;

fn main() {
    let model = etalon_robots::model("puma560").expect("shipped");
    let configs = etalon::plan::random_configurations(&model, 100_000, &mut etalon_tests::rng(1));
    let (n, qs) = (configs.len(), configs.concat());
    let kin = etalon_robots::Kinematics::load(model);
    let prep = kin.prepare(&kin.model().xi());
    let mut best = f64::MAX;
    for _ in 0..7 {
        let t = Instant::now();
        let mut out = Vec::with_capacity(n * 16);
        for q in qs.chunks(6) {
            let p = kin.pose(&prep, q);
            for r in 0..3 {
                out.extend_from_slice(&[p.rot[(r, 0)], p.rot[(r, 1)], p.rot[(r, 2)], p.pos[r]]);
            }
            out.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        }
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&out);
    }
    println!(
        "library fk: {:.1} ns per pose ({:.1} ms for {n})",
        best * 1e9 / n as f64,
        best * 1e3
    );
}
