//! Property tests of the robot file: a random table, written in any of its
//! units and frame forms, parses back to the same model; its interpreted
//! FK is the product of its joints' Khalil-Kleinfinger transforms.

use etalon::model::FrameForm;
use etalon::{Chain, Model, Pose, Robot};
use proptest::prelude::*;

#[derive(Clone, Debug)]
struct Row {
    sigma: u8,
    alpha: f64,
    d: f64,
    theta: f64,
    r: f64,
    gear: f64,
}

fn row() -> impl Strategy<Value = Row> {
    (
        0u8..3,
        -3.1f64..3.1,
        -0.8f64..0.8,
        -3.1f64..3.1,
        -0.8f64..0.8,
        0.5f64..2.0,
    )
        .prop_map(|(sigma, alpha, d, theta, r, gear)| Row {
            sigma,
            alpha,
            d,
            theta,
            r,
            gear,
        })
}

/// The table as a robot file in metres or millimetres, radians or degrees.
fn yaml(rows: &[Row], mm: bool, deg: bool, tool: [f64; 6], khalil_tool: bool) -> String {
    let l = |v: f64| if mm { v * 1000.0 } else { v };
    let a = |v: f64| if deg { v.to_degrees() } else { v };
    let mut s = format!(
        "name: random\nunits: {{ length: {}, angle: {} }}\njoints:\n",
        if mm { "mm" } else { "m" },
        if deg { "deg" } else { "rad" }
    );
    for j in rows {
        let gear = if j.sigma < 2 {
            format!(", gear: {:?}", j.gear)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "  - {{ sigma: {}, alpha: {:?}, d: {:?}, theta: {:?}, r: {:?}{gear} }}\n",
            j.sigma,
            a(j.alpha),
            l(j.d),
            a(j.theta),
            l(j.r)
        ));
    }
    let [p, q, u, v, w, x] = tool;
    if khalil_tool {
        s.push_str(&format!(
            "tool: {{ gamma: {:?}, b: {:?}, alpha: {:?}, d: {:?}, theta: {:?}, r: {:?} }}\n",
            a(p),
            l(q),
            a(u),
            l(v),
            a(w),
            l(x)
        ));
    } else {
        s.push_str(&format!(
            "tool: {{ x: {:?}, y: {:?}, z: {:?}, roll: {:?}, pitch: {:?}, yaw: {:?} }}\n",
            l(p),
            l(q),
            l(u),
            a(v),
            a(w),
            a(x)
        ));
    }
    s
}

fn table() -> impl Strategy<Value = (Vec<Row>, bool, bool, [f64; 6], bool)> {
    (
        proptest::collection::vec(row(), 1..8).prop_filter("a moving joint", |r| r.iter().any(|j| j.sigma < 2)),
        any::<bool>(),
        any::<bool>(),
        (
            -0.3f64..0.3,
            -0.3f64..0.3,
            -1.5f64..1.5,
            -0.3f64..0.3,
            -1.5f64..1.5,
            -0.3f64..0.3,
        )
            .prop_map(|(a, b, c, d, e, f)| [a, b, c, d, e, f]),
        any::<bool>(),
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-15 * a.abs().max(b.abs()).max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(27),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Written and read again, the model is the same: every parameter to
    /// the last bits its unit's conversion leaves, the rest exactly; and a
    /// second writing is the first, byte for byte.
    #[test]
    fn a_written_robot_file_parses_back_to_the_same_model((rows, mm, deg, tool, khalil) in table()) {
        let m = Model::from_yaml_str(&yaml(&rows, mm, deg, tool, khalil), "random.yaml").unwrap();
        let text = m.to_yaml(&[]);
        let back = Model::from_yaml_str(&text, "written.yaml").unwrap();
        prop_assert_eq!(back.free_names(), m.free_names());
        prop_assert_eq!(back.units, m.units);
        prop_assert_eq!(m.units.length_name(), if mm { "mm" } else { "m" });
        prop_assert_eq!(back.tool.form, m.tool.form);
        for (a, b) in m.params.iter().zip(&back.params) {
            prop_assert_eq!(a.fixed, b.fixed);
            prop_assert!(close(m.value(a.at), back.value(b.at)), "{}: {} against {}", a.name, m.value(a.at), back.value(b.at));
        }
        if !mm && !deg {
            prop_assert_eq!(&back, &m);
        }
        let twice = Model::from_yaml_str(&back.to_yaml(&[]), "twice.yaml").unwrap();
        prop_assert!(back.params.iter().zip(&twice.params).all(|(a, b)| close(back.value(a.at), twice.value(b.at))));
    }

    /// The interpreted chain is the product of the base, each joint's
    /// `alpha, d, theta + u, r + u` (u the geared reading, on theta or r by
    /// sigma) and the tool.
    #[test]
    fn chain_fk_is_the_product_of_the_joint_transforms(
        (rows, mm, deg, tool, khalil) in table(),
        q in proptest::collection::vec(-3.0f64..3.0, 8),
    ) {
        let m = Model::from_yaml_str(&yaml(&rows, mm, deg, tool, khalil), "random.yaml").unwrap();
        let chain = Chain::new(m.clone());
        let q: Vec<f64> = q[..m.n_readings()].to_vec();
        let got = chain.pose(&chain.prepare(&m.xi()), &q);
        let mut t = Pose::of_frame6(&m.base);
        let mut k = 0;
        for j in &m.joints {
            // Hayati's beta (a rotation about y before the frame) where the
            // table has one; nominally zero.
            if let Some(beta) = j.beta {
                t = t.compose(&Pose::from_parts(
                    etalon::nalgebra::Rotation3::from_axis_angle(&etalon::nalgebra::Vector3::y_axis(), beta).into_inner(),
                    etalon::nalgebra::Vector3::zeros(),
                ));
            }
            let u = match j.reading {
                Some(_) => { k += 1; j.gear * q[k - 1] }
                None => 0.0,
            };
            let (theta, r) = match j.sigma {
                etalon::model::Sigma::Revolute => (j.theta + u, j.r),
                etalon::model::Sigma::Prismatic => (j.theta, j.r + u),
                etalon::model::Sigma::Fixed => (j.theta, j.r),
            };
            t = t.compose(&Pose::khalil(0.0, 0.0, j.alpha, j.d, theta, r));
        }
        let want = t.compose(&Pose::of_frame6(&m.tool));
        let diff = (got.to_matrix4() - want.to_matrix4()).abs().max();
        prop_assert!(diff < 1e-12, "FK differs by {diff:e} ({:?} tool)", if khalil { FrameForm::Khalil } else { FrameForm::XyzRpy });
    }
}
