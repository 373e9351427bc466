//! The generated code, read as a person reads it: a snapshot of a two-joint
//! robot's expansion (reviewed when it changes: `cargo insta review`), and
//! properties of the folding that a wrong generator would break.

use etalon_codegen::{Spec, generate, stats};
use etalon_model::Model;

/// The expansion of `yaml` as `#[etalon::robot("robots/<name>.yaml")]`
/// on a type named after the robot.
fn expand(yaml: &str) -> String {
    let name = Model::from_yaml_str(yaml, "robot.yaml").expect("valid").name;
    let file = format!("{name}.yaml");
    let model = Model::from_yaml_str(yaml, &file).expect("valid");
    let ty: String = name[..1].to_uppercase() + &name[1..];
    let tokens = generate(&model, &Spec::new(&ty, &format!("/robots/{file}"), &file));
    let mut file: syn::File = syn::parse2(tokens).expect("the generated code parses");
    // The items only `std` gives (the parsed model, the `Robot` impl) sit in
    // a `with_std!` invocation, whose body a formatter leaves as tokens:
    // formatted as the items they are, as `cargo expand` shows them.
    let mut std_items = String::new();
    file.items.retain(|item| match item {
        syn::Item::Macro(m) if m.mac.path.segments.last().is_some_and(|s| s.ident == "with_std") => {
            let body: syn::File = syn::parse2(m.mac.tokens.clone()).expect("with_std! holds items");
            std_items = prettyplease::unparse(&body);
            false
        }
        _ => true,
    });
    let indented: String = std_items
        .lines()
        .map(|l| {
            if l.is_empty() {
                "\n".to_string()
            } else {
                format!("    {l}\n")
            }
        })
        .collect();
    format!(
        "{}::etalon::__private::with_std! {{\n{indented}}}\n",
        prettyplease::unparse(&file)
    )
}

/// A two-joint arm with a fixed 90-degree twist in its tool, base and tool
/// fixed and one gear held: small enough to read whole.
const TWO: &str = "\
name: two
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0.1 }
  - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0, beta: false }
tool: { alpha: 90, d: 0.25 }
fixed: [base, j1.gear, tool]
";

#[test]
fn a_two_joint_robot_expands_to_readable_code() {
    insta::assert_snapshot!(expand(TWO));
}

/// The forms a two-joint snapshot does not show: a base in the `x .. yaw`
/// form, a prismatic joint, Hayati's beta between parallel axes, and a
/// coupling of the readings; fixed where a free parameter would only make
/// the snapshot longer.
const FORMS: &str = "\
name: forms
units: { length: mm, angle: deg }
base: { x: 100, z: 400, yaw: 30 }
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }
  - { sigma: 1, alpha: 90, d: 50, theta: 0, r: 200, limits: [0, 300] }
  - { sigma: 0, alpha: 0, d: 300, theta: 0, r: 0 }
coupling: [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]]
fixed: [j1, j2.alpha, j2.theta, j3.alpha, j3.gear, tool]
";

#[test]
fn a_prismatic_joint_a_beta_a_coupling_and_an_x_yaw_base_expand_to_readable_code() {
    let code = expand(FORMS);
    // Beta between the parallel axes 2 and 3 and the base's yaw are free
    // (prepared once: their sines are fields); the coupling's 0.5 is a
    // literal; the prismatic joint's offset r is bound by name.
    for needle in ["\"j3.beta\"", "\"base.yaw\"", "0.5f64", "let j2_r: f64 = c.xi[7];"] {
        assert!(code.contains(needle), "no `{needle}` in\n{code}");
    }
    insta::assert_snapshot!(code);
}

#[test]
fn a_fixed_quarter_turn_costs_no_sine_and_folds_to_literals() {
    let code = expand(TWO);
    // The fixed alpha of 90 degrees is an axis permutation: the only sin_cos
    // calls are the two joints' variables (plus the free alphas in prepare),
    // in the walk the three functions share, which each calls once.
    let walk_fn = code.split("fn frames(").nth(1).expect("the shared walk");
    let walk_fn = walk_fn.split("pub fn pose(").next().unwrap();
    assert_eq!(walk_fn.matches("sin_cos(").count(), 2, "{walk_fn}");
    let after = code.split("pub fn pose(").nth(1).unwrap();
    let after = after.split("impl ::etalon::Robot").next().unwrap();
    assert_eq!(after.matches("sin_cos(").count(), 0, "{after}");
    assert_eq!(after.matches("c.frames(q)").count(), 3, "{after}");
    assert!(
        !code.contains("sin_cos(1.5707963267948966"),
        "a constant angle reached sin_cos"
    );
    // Folded constants appear as literals: the fixed tool d of 0.25 m.
    assert!(walk_fn.contains("0.25f64"), "{walk_fn}");
    let s = stats(&Model::from_yaml_str(TWO, "two.yaml").unwrap());
    assert_eq!(s.fk_sin_cos, 2);
}

/// The PUMA 560 with every parameter free caches 31 distinct values: the
/// base frame in the `x .. yaw` form (its origin is xi itself; its x column
/// after the pitch, 2 products and the sine of the pitch, which roll leaves
/// alone; its y and z columns, 6) and the sine and cosine of its yaw, which
/// the pitch axis needs (11); and the sine and cosine of each constant
/// angle: six alphas, j3's beta, the tool's yaw, pitch and roll (20). A
/// value exported twice (the first generator cached 46 slots) or a constant
/// exported at all breaks the count.
#[test]
fn every_cached_value_is_cached_once() {
    let puma = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/puma560.yaml")).unwrap();
    let model = Model::from_yaml_str(&puma, "puma560.yaml").unwrap();
    let code = expand(&puma);
    let fields = code
        .split("pub xi: [f64; 43],")
        .nth(1)
        .unwrap()
        .split('}')
        .next()
        .unwrap()
        .trim()
        .replace('\n', " ");
    assert_eq!(stats(&model).cached, 31, "{fields}");
    // No generated local is a bare counter: names say their frame.
    assert!(!code.contains("let t1:"));
    for name in [
        "let (s3, c3) = ::etalon::__private::sin_cos(th3)",
        "let p4_x: f64",
        "ca1,",
    ] {
        assert!(code.contains(name), "no `{name}` in\n{code}");
    }
}
