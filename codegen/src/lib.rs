//! Code generation for etalon robots: from a parsed [`Model`] to a Rust type
//! with unrolled forward kinematics, the 6 x P parameter Jacobian and the
//! 6 x n joint Jacobian.
//!
//! This is a normal library so that it can be tested without the compiler in
//! the loop; the proc-macro crate only reads the file and calls
//! [`generate`].
//!
//! The generated code works in two phases. `prepare(xi)` computes everything
//! that depends on the parameters only (sines and cosines of constant angles,
//! the base frame and its parameter axes) once per parameter vector; the
//! per-reading functions then cost one `sin_cos` per revolute joint plus the
//! products that constants do not fold away.
//!
//! ```
//! let model = etalon_model::Model::from_yaml_str(
//!     "name: one\njoints:\n  - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0 }\nfixed: [base, tool]\n",
//!     "one.yaml",
//! ).unwrap();
//! let spec = etalon_codegen::Spec::new("One", "/robots/one.yaml", "one.yaml");
//! let code = etalon_codegen::generate(&model, &spec).to_string();
//! assert!(code.contains("pub struct One"));
//! ```

mod doc;
mod literal;
pub mod sym;
mod walk;

use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote};

use etalon_model::Model;

pub use walk::Stats;

/// What the user wrote around the robot file.
pub struct Spec {
    /// Name of the generated type.
    pub name: Ident,
    /// Visibility of the generated type (`pub`, `pub(crate)`, empty).
    pub vis: TokenStream,
    /// Attributes to put on the type (the user's docs and derives).
    pub attrs: TokenStream,
    /// Absolute path of the YAML file, for `include_str!` (rebuild tracking).
    pub yaml_path: String,
    /// The path as the user wrote it, for messages.
    pub file_label: String,
}

impl Spec {
    /// A public type `name` for the file at `yaml_path`.
    pub fn new(name: &str, yaml_path: &str, file_label: &str) -> Spec {
        Spec {
            name: Ident::new(name, Span::call_site()),
            vis: quote!(pub),
            attrs: TokenStream::new(),
            yaml_path: yaml_path.to_string(),
            file_label: file_label.to_string(),
        }
    }
}

/// The generated items for one robot.
pub fn generate(model: &Model, spec: &Spec) -> TokenStream {
    let frames = format_ident!("{}Frames", spec.name);
    let lanes = format_ident!("{}FramesLanes", spec.name);
    let generated = walk::Generated::new(model, &frames, &lanes);
    let Spec {
        name,
        vis,
        attrs,
        yaml_path,
        file_label,
    } = spec;
    let prepared = format_ident!("{}Prepared", name);
    let n = walk::index(model.n_readings());
    let p = walk::index(model.n_free());
    let names = model.free_params().map(|p| p.name.as_str());
    let nominal = model.free_params().map(|p| sym::lit(p.nominal));
    let literal = literal::model(model);
    let table_doc = doc::table(model, file_label);
    let prepare_body = &generated.prepare;
    let field_names = &generated.fields;
    let frames_body = &generated.frames;
    let frame_fields = &generated.frame_fields;
    let fk_body = &generated.pose;
    let lanes_body = &generated.frames_lanes;
    let lane_fields = &generated.lane_fields;
    let poses_body = &generated.poses;
    let jac_body = &generated.param_jacobian;
    let joint_body = &generated.joint_jacobian;
    let stats = generated.stats;
    let fk_doc = format!(
        "Pose of the end effector in the world frame for readings `q` (SI). Costs {} sin_cos and {} bound products or sums.",
        stats.fk_sin_cos, stats.fk_ops
    );
    // The one lint the generated code asks to silence: the file's angles in
    // radians (90 degrees is 1.5707963267948966) are the values written, not
    // approximations of `FRAC_PI_2`.
    let allow = quote!(#[allow(clippy::approx_constant)]);
    let prep_doc = format!(
        "Everything of [`{name}`] that depends on the parameters only: {} values, computed once per parameter vector.",
        stats.cached
    );
    quote! {
        #attrs
        #[doc = #table_doc]
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        #vis struct #name;

        #[doc = #prep_doc]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #vis struct #prepared {
            /// The parameter vector this was prepared for.
            pub xi: [f64; #p],
            #(#field_names: f64,)*
        }

        #allow
        impl #name {
            /// Number of joint readings.
            pub const N: usize = #n;
            /// Number of free parameters (the length of xi).
            pub const P: usize = #p;
            /// Names of the free parameters, in vector order.
            pub const PARAM_NAMES: [&'static str; #p] = [#(#names),*];
            /// Nominal parameter vector (SI).
            pub const NOMINAL: [f64; #p] = [#(#nominal),*];
            /// The robot file this type was compiled from.
            pub const YAML: &'static str = include_str!(#yaml_path);

            /// Precomputes what depends on the parameters `xi` only (SI).
            #[inline]
            pub fn prepare(xi: &[f64; #p]) -> #prepared {
                #prepare_body
                #prepared { xi: *xi, #(#field_names),* }
            }
        }

        /// The chain walked at one reading vector: the frames' values that
        /// the pose and the Jacobians read, computed by one function they share.
        struct #frames {
            #(#frame_fields: f64,)*
        }

        /// The values of the chain's walk that the pose reads, for four
        /// configurations at once.
        struct #lanes {
            #(#lane_fields: ::etalon::__private::F64x4,)*
        }

        #allow
        impl #prepared {
            /// The chain walked at four reading vectors at once (one per lane).
            #[inline(always)]
            #[allow(unused_variables)]
            fn frames_lanes(&self, q: &[::etalon::__private::F64x4; #n]) -> #lanes {
                let c = self;
                #lanes_body
            }

            /// Poses at many configurations (`out[i]` for `qs[i]`, SI), four
            /// at a time: the same arithmetic as [`Self::pose`] on four lanes,
            /// with a lane-wise `sin_cos` within 1 ulp of the library's (angles
            /// up to 1e5 rad; beyond, the library's), so each pose equals
            /// `pose(qs[i])` to rounding. Panics if the lengths differ.
            #[inline]
            pub fn poses(&self, qs: &[[f64; #n]], out: &mut [::etalon::Pose]) {
                let c = self;
                #poses_body
            }

            /// The chain walked at readings `q` (SI), inlined into each caller.
            #[inline(always)]
            fn frames(&self, q: &[f64; #n]) -> #frames {
                let c = self;
                #frames_body
            }

            #[doc = #fk_doc]
            #[inline]
            pub fn pose(&self, q: &[f64; #n]) -> ::etalon::Pose {
                let c = self;
                #fk_body
            }

            /// Pose, and the 6 x P parameter Jacobian's columns (world-frame
            /// twists `[dp/dxi; dw/dxi]`) written into `jac`.
            #[inline]
            pub fn pose_param_jacobian(&self, q: &[f64; #n], jac: &mut [[f64; 6]; #p]) -> ::etalon::Pose {
                let c = self;
                #jac_body
            }

            /// Pose, and the 6 x n joint Jacobian's columns (one twist per
            /// reading) written into `jac`.
            #[inline]
            pub fn pose_joint_jacobian(&self, q: &[f64; #n], jac: &mut [[f64; 6]; #n]) -> ::etalon::Pose {
                let c = self;
                #joint_body
            }
        }

        // The parsed model and the `Robot` trait need etalon's `std`; the
        // kinematics above do not (a `#![no_std]` crate embeds them).
        ::etalon::__private::with_std! {
        #allow
        impl #name {
            /// The parsed model (built once, from the table parsed when the type
            /// was compiled: the same as a parse of [`Self::YAML`]).
            pub fn robot_model() -> &'static ::etalon::Model {
                static MODEL: ::etalon::__private::OnceLock<::etalon::Model> = ::etalon::__private::OnceLock::new();
                MODEL.get_or_init(|| #literal)
            }
        }

        #[automatically_derived]
        impl ::etalon::Robot for #name {
            type Prepared = #prepared;

            fn model(&self) -> &::etalon::Model {
                Self::robot_model()
            }

            fn prepare(&self, xi: &[f64]) -> #prepared {
                #name::prepare(xi.try_into().expect("xi must have one value per free parameter"))
            }

            fn pose(&self, prep: &#prepared, q: &[f64]) -> ::etalon::Pose {
                prep.pose(q.try_into().expect("one reading per moving joint"))
            }

            fn pose_param_jacobian(&self, prep: &#prepared, q: &[f64], jac: &mut [[f64; 6]]) -> ::etalon::Pose {
                let q = q.try_into().expect("one reading per moving joint");
                prep.pose_param_jacobian(q, jac.try_into().expect("one column per free parameter"))
            }

            fn pose_joint_jacobian(&self, prep: &#prepared, q: &[f64], jac: &mut [[f64; 6]]) -> ::etalon::Pose {
                let q = q.try_into().expect("one reading per moving joint");
                prep.pose_joint_jacobian(q, jac.try_into().expect("one column per reading"))
            }

            fn n_params(&self) -> usize {
                #p
            }

            fn n_readings(&self) -> usize {
                #n
            }
        }
        }
    }
}

/// Operation counts of the generated code, for the documentation and tests.
pub fn stats(model: &Model) -> Stats {
    walk::Generated::new(model, &format_ident!("Frames"), &format_ident!("FramesLanes")).stats
}
