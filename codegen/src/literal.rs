//! The parsed model as a Rust expression that builds it: the generated
//! type's `robot_model()` constructs its [`Model`] from this instead of
//! parsing its YAML at run time (a third of a one-pose `etalon fk` process
//! went to that parse). Numbers are written as the shortest literals that
//! read back to them, so the model built is the parsed one exactly; a test holds every shipped robot's
//! `robot_model()` equal to a parse of its file.

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use etalon_model::{Frame6, Joint, Model, Param, ParamKind, ParamRef, Uncertainty, UrdfChain};

/// A float literal: Rust writes and reads the shortest text that
/// round-trips, so the value is exact (a model's numbers are finite).
fn num(v: f64) -> TokenStream {
    let lit = proc_macro2::Literal::f64_suffixed(v);
    quote!(#lit)
}

fn nums(v: &[f64]) -> TokenStream {
    let v = v.iter().map(|&x| num(x));
    quote!([#(#v),*])
}

fn string(s: &str) -> TokenStream {
    quote!(::std::string::String::from(#s))
}

fn option<T>(v: &Option<T>, f: impl Fn(&T) -> TokenStream) -> TokenStream {
    match v {
        Some(x) => {
            let x = f(x);
            quote!(::core::option::Option::Some(#x))
        }
        None => quote!(::core::option::Option::None),
    }
}

/// A unit variant of one of the model's enums, by its `Debug` name (a
/// variant whose `Debug` differed from its name would not compile: the
/// shipped robots' test compiles every enum's variants in use).
fn variant(ty: &str, name: impl std::fmt::Debug) -> TokenStream {
    let ty = Ident::new(ty, Span::call_site());
    let v = Ident::new(&format!("{name:?}"), Span::call_site());
    quote!(::etalon::model::#ty::#v)
}

fn kind(k: ParamKind) -> TokenStream {
    variant("ParamKind", k)
}

fn at(r: ParamRef) -> TokenStream {
    match r {
        ParamRef::Base(k) => {
            let k = kind(k);
            quote!(::etalon::model::ParamRef::Base(#k))
        }
        ParamRef::Tool(k) => {
            let k = kind(k);
            quote!(::etalon::model::ParamRef::Tool(#k))
        }
        ParamRef::Joint(j, k) => {
            let k = kind(k);
            quote!(::etalon::model::ParamRef::Joint(#j, #k))
        }
    }
}

fn frame(f: &Frame6) -> TokenStream {
    let form = variant("FrameForm", f.form);
    let values = nums(&f.values);
    quote!(::etalon::model::Frame6 { form: #form, values: #values })
}

fn joint(j: &Joint) -> TokenStream {
    let sigma = variant("Sigma", j.sigma);
    let beta = option(&j.beta, |&b| num(b));
    let (alpha, d, theta, r, gear) = (num(j.alpha), num(j.d), num(j.theta), num(j.r), num(j.gear));
    let limits = option(&j.limits, |&(lo, hi)| {
        let (lo, hi) = (num(lo), num(hi));
        quote!((#lo, #hi))
    });
    let reading = option(&j.reading, |&k| quote!(#k));
    let name = option(&j.name, |n| string(n));
    quote!(::etalon::model::Joint {
        sigma: #sigma, beta: #beta, alpha: #alpha, d: #d, theta: #theta, r: #r,
        gear: #gear, limits: #limits, reading: #reading, name: #name,
    })
}

fn param(p: &Param) -> TokenStream {
    let (name, at, nominal, in_file, fixed) = (
        string(&p.name),
        at(p.at),
        num(p.nominal),
        num(p.nominal_in_file),
        p.fixed,
    );
    quote!(::etalon::model::Param { name: #name, at: #at, nominal: #nominal, nominal_in_file: #in_file, fixed: #fixed })
}

fn rows(m: &[Vec<f64>]) -> TokenStream {
    let rows = m.iter().map(|r| {
        let r = r.iter().map(|&x| num(x));
        quote!(::std::vec![#(#r),*])
    });
    quote!(::std::vec![#(#rows),*])
}

fn urdf(u: &UrdfChain) -> TokenStream {
    let (file, base, tip) = (string(&u.file), string(&u.base), string(&u.tip));
    quote!(::etalon::model::UrdfChain { file: #file, base: #base, tip: #tip })
}

fn uncertainty(u: &Uncertainty) -> TokenStream {
    let names = u.parameters.iter().map(|n| string(n));
    let (cov, measured) = (rows(&u.covariance), num(u.measured));
    quote!(::etalon::model::Uncertainty {
        parameters: ::std::vec![#(#names),*], covariance: #cov, measured: #measured,
    })
}

/// An expression of type `::etalon::Model` equal to `model`.
pub fn model(model: &Model) -> TokenStream {
    let name = string(&model.name);
    let description = option(&model.description, |d| string(d));
    let length = variant("LengthUnit", model.units.length);
    let angle = variant("AngleUnit", model.units.angle);
    let (base, tool) = (frame(&model.base), frame(&model.tool));
    let joints = model.joints.iter().map(joint);
    let coupling = option(&model.coupling, |c| rows(c));
    let params = model.params.iter().map(param);
    let urdf = option(&model.urdf, urdf);
    let unc = option(&model.uncertainty, uncertainty);
    quote!(::etalon::Model {
        name: #name,
        description: #description,
        units: ::etalon::model::Units { length: #length, angle: #angle },
        base: #base,
        tool: #tool,
        joints: ::std::vec![#(#joints),*],
        coupling: #coupling,
        params: ::std::vec![#(#params),*],
        urdf: #urdf,
        uncertainty: #unc,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_are_their_bits_and_variants_their_names() {
        let m = etalon_model::Model::from_yaml_str(
            "name: two\nunits: { length: mm, angle: deg }\nbase: { gamma: 1, b: 2, alpha: 0, d: 0, theta: 0, r: 0 }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-10, 10], name: a }\n  - { sigma: 1, alpha: 90, d: 300, theta: 0, r: 0, gear: 2 }\n",
            "two.yaml",
        )
        .unwrap();
        let code = super::model(&m).to_string();
        assert!(
            code.contains("0.3f64") && code.contains("0.017453292519943295f64"),
            "{code}"
        );
        for v in [
            "Sigma :: Prismatic",
            "FrameForm :: Khalil",
            "LengthUnit :: Mm",
            "AngleUnit :: Deg",
            "ParamRef :: Joint (1usize , :: etalon :: model :: ParamKind :: Gear)",
        ] {
            assert!(code.contains(v), "{v} not in {code}");
        }
        // The expression parses as Rust.
        syn::parse_str::<syn::Expr>(&code).expect("an expression");
    }
}
