//! The `#[etalon::robot("file.yaml")]` attribute. Thin by design: it reads
//! the file named relative to the crate's `CARGO_MANIFEST_DIR`, lets
//! `etalon-model` parse and validate it and `etalon-codegen` write the code.
//! Every mistake becomes a compile error on the path literal.

use proc_macro::TokenStream;
use quote::quote;
use syn::{ItemStruct, LitStr, parse_macro_input};

/// Compiles a robot file into the unit struct it is put on.
///
/// ```ignore
/// #[etalon::robot("robots/puma560.yaml")]
/// pub struct Puma560;
/// ```
#[proc_macro_attribute]
pub fn robot(attr: TokenStream, item: TokenStream) -> TokenStream {
    let path = parse_macro_input!(attr as LitStr);
    let item = parse_macro_input!(item as ItemStruct);
    match expand(&path, &item) {
        Ok(ts) => ts.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

fn expand(path: &LitStr, item: &ItemStruct) -> syn::Result<proc_macro2::TokenStream> {
    let err = |m: String| syn::Error::new(path.span(), format!("etalon: {m}"));
    if !matches!(item.fields, syn::Fields::Unit) || !item.generics.params.is_empty() {
        return Err(syn::Error::new_spanned(
            &item.ident,
            "etalon: #[robot] goes on a unit struct without generics, e.g. `pub struct Puma560;`",
        ));
    }
    let label = path.value();
    let rel = std::path::Path::new(&label);
    if rel.is_absolute() {
        return Err(err(format!(
            "`{label}` is an absolute path; name the robot file relative to the crate's Cargo.toml (CARGO_MANIFEST_DIR)"
        )));
    }
    let dir = std::env::var("CARGO_MANIFEST_DIR")
        .map_err(|_| err("CARGO_MANIFEST_DIR is not set; build with cargo".into()))?;
    let full = std::path::Path::new(&dir).join(rel);
    let src = etalon_model::limits::read_text(&full).map_err(|e| {
        err(format!(
            "cannot read robot file `{label}` (relative to CARGO_MANIFEST_DIR): {}",
            io_reason(&e)
        ))
    })?;
    let model = etalon_model::Model::from_yaml_str(&src, &label).map_err(|e| {
        // One compile error per mistake, so all of them show in one build.
        let mut all = e.all().map(|m| {
            let mut one = m.clone();
            one.more = Box::default();
            err(one.to_string())
        });
        let mut first = all.next().expect("an error has at least one mistake");
        all.for_each(|m| first.combine(m));
        first
    })?;
    let full = full
        .to_str()
        .ok_or_else(|| err(format!("`{label}` is not valid UTF-8")))?;
    let attrs = &item.attrs;
    let spec = etalon_codegen::Spec {
        name: item.ident.clone(),
        vis: {
            let v = &item.vis;
            quote!(#v)
        },
        attrs: quote!(#(#attrs)*),
        yaml_path: full.to_string(),
        file_label: label.clone(),
    };
    Ok(etalon_codegen::generate(&model, &spec))
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}
