//! The symbolic chain walk behind the generated functions.
//!
//! It walks the same elementary motions as the interpreted reference
//! (`Model::motions`, used by `etalon::Chain` too), over symbolic scalars:
//! constants fold, and each free motion's axis and origin are recorded as
//! the walk passes them, so that the parameter Jacobian comes out of the same
//! pass as the pose (`docs/kinematics.md`, section 5).
//!
//! Locals are named after the frame they belong to: frame 0 is the base
//! (world to frame 0), `1..n` the joints' frames, `e` the end effector.
//! `x3_y` is the y component of frame 3's x axis, `p3_z` the z component of
//! its origin, `s3`, `c3` the sine and cosine of joint 3's variable angle.
//! A suffix names the motion a value comes out of where it is not the
//! frame's last: `a` alpha, `b` beta (or the base's and tool's b), `d` d,
//! `g` gamma, and in the `x .. yaw` form of base and tool `x`, `y`, `w`
//! yaw, `p` pitch (`z3a_x` is z of frame 3 after its alpha). Sines and cosines of
//! angles that do not move (prepared once) are `sa3`, `ca3` and so on; the
//! twist of a rotation has its lever `l3a_*` (end effector minus the axis'
//! origin) and linear part `v3a_*`.

use std::collections::{HashMap, HashSet};

use proc_macro2::{Ident, Literal, Span, TokenStream, TokenTree};
use quote::quote;

use crate::sym::{Code, Sym};
use etalon_model::trig::sin_cos_exact;
use etalon_model::{Model, ParamKind, ParamRef};

/// Operation counts of the generated code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// `sin_cos` calls in the pose function.
    pub fk_sin_cos: usize,
    /// Bound products or sums in the pose function.
    pub fk_ops: usize,
    /// Bound products or sums in the pose + parameter Jacobian function.
    pub jacobian_ops: usize,
    /// `sin_cos` calls in `prepare`.
    pub prepare_sin_cos: usize,
    /// Values cached by `prepare`.
    pub cached: usize,
}

type V3 = [Sym; 3];

const AXES: [&str; 3] = ["x", "y", "z"];
const TWIST_ROWS: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

#[derive(Clone)]
struct Frame {
    /// Columns x, y, z of the rotation.
    cols: [V3; 3],
    p: V3,
}

impl Frame {
    fn identity() -> Frame {
        let c = |i: usize| -> V3 { std::array::from_fn(|r| Sym::C(if r == i { 1.0 } else { 0.0 })) };
        Frame {
            cols: [c(0), c(1), c(2)],
            p: std::array::from_fn(|_| Sym::C(0.0)),
        }
    }
}

/// Where a motion acts: its axis, and for a rotation the axis' origin.
#[derive(Clone)]
struct Axis {
    axis: V3,
    origin: Option<V3>,
}

/// The frame a parameter belongs to, as it appears in names.
fn frame_label(at: ParamRef) -> String {
    match at {
        ParamRef::Base(_) => "0".into(),
        ParamRef::Joint(j, _) => (j + 1).to_string(),
        ParamRef::Tool(_) => "e".into(),
    }
}

/// The suffix of the values a motion produces: none for theta and r, z and
/// roll (the frame's last rotation and translation in either form).
fn stage(kind: ParamKind) -> &'static str {
    match kind {
        ParamKind::Gamma => "g",
        ParamKind::B | ParamKind::Beta => "b",
        ParamKind::Alpha => "a",
        ParamKind::D => "d",
        ParamKind::X => "x",
        ParamKind::Y => "y",
        ParamKind::Yaw => "w",
        ParamKind::Pitch => "p",
        ParamKind::Theta | ParamKind::R | ParamKind::Z | ParamKind::Roll | ParamKind::Gear => "",
    }
}

/// The motion's letter in the names of its sine, cosine and twist.
fn letter(kind: ParamKind) -> &'static str {
    match kind {
        ParamKind::Theta => "t",
        ParamKind::R => "r",
        ParamKind::Roll => "o",
        ParamKind::Z => "z",
        other => stage(other),
    }
}

fn axis_of(f: &Frame, kind: ParamKind) -> Axis {
    Axis {
        axis: f.cols[kind.axis()].clone(),
        origin: kind.is_rotation().then(|| f.p.clone()),
    }
}

/// Right-multiplies `f` by the rotation `kind` of frame `label` with sine
/// `s` and cosine `c`.
fn rotate(code: &mut Code, f: &mut Frame, label: &str, kind: ParamKind, s: &Sym, c: &Sym) {
    // About axis a, the two other columns (u, v) turn: u' = c u + s v,
    // v' = c v - s u, with (u, v) = (y, z) for x, (z, x) for y, (x, y) for z.
    let (iu, iv) = match kind.axis() {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let st = stage(kind);
    let (u, v) = (f.cols[iu].clone(), f.cols[iv].clone());
    let nu: V3 = std::array::from_fn(|r| {
        code.sop(
            &format!("{}{label}{st}_{}", AXES[iu], AXES[r]),
            &[(c.clone(), u[r].clone()), (s.clone(), v[r].clone())],
        )
    });
    let nv: V3 = std::array::from_fn(|r| {
        code.sop(
            &format!("{}{label}{st}_{}", AXES[iv], AXES[r]),
            &[(c.clone(), v[r].clone()), (s.neg(), u[r].clone())],
        )
    });
    f.cols[iu] = nu;
    f.cols[iv] = nv;
}

/// Moves `f` by `t` along the axis of `kind`.
fn translate(code: &mut Code, f: &mut Frame, label: &str, kind: ParamKind, t: &Sym) {
    let a = f.cols[kind.axis()].clone();
    let st = stage(kind);
    f.p = std::array::from_fn(|r| {
        code.sop(
            &format!("p{label}{st}_{}", AXES[r]),
            &[(Sym::C(1.0), f.p[r].clone()), (t.clone(), a[r].clone())],
        )
    });
}

struct Ctx<'m> {
    model: &'m Model,
    free: HashMap<ParamRef, usize>,
    /// Each free parameter's local in the per-reading functions (`j2_gear`).
    names: Vec<Ident>,
    moving: Vec<usize>,
    coupling: Vec<Vec<f64>>,
}

impl Ctx<'_> {
    fn is_free(&self, at: ParamRef) -> bool {
        self.free.contains_key(&at)
    }

    /// The parameter's value in `prepare` (reads `xi`).
    fn in_prepare(&self, at: ParamRef) -> Sym {
        match self.free.get(&at) {
            Some(&i) => {
                let i = index(i);
                Sym::var(quote!(xi[#i]))
            }
            None => Sym::C(self.model.value(at)),
        }
    }

    /// The parameter's value in the per-reading functions (reads `c.xi`).
    fn in_walk(&self, at: ParamRef) -> Sym {
        match self.free.get(&at) {
            Some(&i) => {
                let name = &self.names[i];
                Sym::var(quote!(#name))
            }
            None => Sym::C(self.model.value(at)),
        }
    }
}

/// What `prepare` hands to the per-reading functions.
struct Prepared {
    code: Code,
    /// The cached values, each a field named after the local it holds.
    fields: Vec<Ident>,
    by_expr: HashMap<String, Ident>,
    base: Frame,
    base_axes: Vec<(ParamRef, Axis)>,
    /// (sin, cos) of every angle that does not move with a reading.
    angles: HashMap<ParamRef, (Sym, Sym)>,
    /// The free parameters' locals in the per-reading functions.
    names: Vec<Ident>,
}

impl Prepared {
    /// The value `s` as the per-reading functions see it: a constant, a
    /// free parameter (its local, bound from `c.xi`), or a field of the
    /// prepared struct (one per value).
    fn export(&mut self, s: &Sym) -> Sym {
        let Sym::V { e, neg } = s else { return s.clone() };
        let key = e.to_string();
        let seen = if let Some(index) = key.strip_prefix("xi [").and_then(|r| r.strip_suffix(']')) {
            let i: usize = index.trim().trim_end_matches("usize").parse().expect("an xi index");
            let name = &self.names[i];
            quote!(#name)
        } else {
            let field = self.by_expr.entry(key).or_insert_with(|| {
                let id = Ident::new(&e.to_string(), Span::call_site());
                self.fields.push(id.clone());
                id
            });
            quote!(c.#field)
        };
        Sym::V { e: seen, neg: *neg }
    }

    fn export3(&mut self, v: &V3) -> V3 {
        std::array::from_fn(|r| self.export(&v[r]))
    }
}

fn prepare(ctx: &Ctx) -> Prepared {
    let mut pr = Prepared {
        code: Code::new(),
        fields: Vec::new(),
        by_expr: HashMap::new(),
        base: Frame::identity(),
        base_axes: Vec::new(),
        angles: HashMap::new(),
        names: ctx.names.clone(),
    };
    let motions = ctx.model.motions();
    // The base frame depends on xi only: walk it here, once.
    let mut f = Frame::identity();
    let mut axes = Vec::new();
    for m in motions.iter().filter(|m| matches!(m.at, ParamRef::Base(_))) {
        let (at, k) = (m.at, m.at.kind());
        if ctx.is_free(at) {
            axes.push((at, axis_of(&f, k)));
        }
        let v = ctx.in_prepare(at);
        if k.is_rotation() {
            let (s, c) = pr.code.sin_cos(&format!("{}0", letter(k)), &v);
            rotate(&mut pr.code, &mut f, "0", k, &s, &c);
        } else {
            translate(&mut pr.code, &mut f, "0", k, &v);
        }
    }
    pr.base = Frame {
        cols: [pr.export3(&f.cols[0]), pr.export3(&f.cols[1]), pr.export3(&f.cols[2])],
        p: pr.export3(&f.p),
    };
    pr.base_axes = axes
        .iter()
        .map(|(at, a)| {
            let axis = pr.export3(&a.axis);
            let origin = a.origin.as_ref().map(|o| pr.export3(o));
            (*at, Axis { axis, origin })
        })
        .collect();
    // Constant angles of the joints and the tool.
    for m in motions.iter().filter(|m| !matches!(m.at, ParamRef::Base(_))) {
        if m.at.kind().is_rotation() && m.reading.is_none() {
            let v = ctx.in_prepare(m.at);
            let (s, c) = pr
                .code
                .sin_cos(&format!("{}{}", letter(m.at.kind()), frame_label(m.at)), &v);
            let sc = (pr.export(&s), pr.export(&c));
            pr.angles.insert(m.at, sc);
        }
    }
    pr
}

#[derive(Clone)]
struct Walk {
    code: Code,
    frame: Frame,
    axes: HashMap<ParamRef, Axis>,
    /// The motion each reading's joint variable drives.
    var: Vec<ParamRef>,
    /// Twists already computed, by motion.
    twists: HashMap<ParamRef, [Sym; 6]>,
}

impl Walk {
    /// The twist of motion `at` at the end effector, computed once.
    fn twist(&mut self, at: ParamRef) -> [Sym; 6] {
        if let Some(t) = self.twists.get(&at) {
            return t.clone();
        }
        let Axis { axis: a, origin } = self.axes.get(&at).cloned().expect("every moving motion is walked");
        let t = match origin {
            None => [
                a[0].clone(),
                a[1].clone(),
                a[2].clone(),
                Sym::C(0.0),
                Sym::C(0.0),
                Sym::C(0.0),
            ],
            Some(o) => {
                let name = format!("{}{}", frame_label(at), letter(at.kind()));
                let p_e = self.frame.p.clone();
                let code = &mut self.code;
                let d: V3 = std::array::from_fn(|r| code.sub(&format!("l{name}_{}", AXES[r]), &p_e[r], &o[r]));
                let mut cross = |r: usize, i: usize, j: usize| {
                    code.sop(
                        &format!("v{name}_{}", AXES[r]),
                        &[(a[i].clone(), d[j].clone()), (a[j].neg(), d[i].clone())],
                    )
                };
                let (v0, v1, v2) = (cross(0, 1, 2), cross(1, 2, 0), cross(2, 0, 1));
                [v0, v1, v2, a[0].clone(), a[1].clone(), a[2].clone()]
            }
        };
        self.twists.insert(at, t.clone());
        t
    }

    /// `sum_i scale_i * twist(var_i)`, bound to `{name}_{row}`.
    fn combine(&mut self, name: &str, scale: &[Sym]) -> [Sym; 6] {
        let vars: Vec<[Sym; 6]> = self.var.clone().into_iter().map(|at| self.twist(at)).collect();
        std::array::from_fn(|r| {
            let terms: Vec<(Sym, Sym)> = vars.iter().zip(scale).map(|(t, s)| (s.clone(), t[r].clone())).collect();
            self.code.sop(&format!("{name}_{}", TWIST_ROWS[r]), &terms)
        })
    }
}

fn walk(ctx: &Ctx, pr: &Prepared) -> Walk {
    let mut code = Code::new();
    let n = ctx.moving.len();
    // Effective readings u = C diag(K) q.
    let geared: Vec<Sym> = (0..n)
        .map(|k| {
            let gear = ctx.in_walk(ParamRef::Joint(ctx.moving[k], ParamKind::Gear));
            code.mul(&format!("g{}", k + 1), &gear, &Sym::var(reading(k)))
        })
        .collect();
    let u: Vec<Sym> = (0..n)
        .map(|i| {
            let terms: Vec<(Sym, Sym)> = (0..n)
                .map(|k| (Sym::C(ctx.coupling[i][k]), geared[k].clone()))
                .collect();
            code.sop(&format!("u{}", i + 1), &terms)
        })
        .collect();
    let mut f = pr.base.clone();
    let mut axes: HashMap<ParamRef, Axis> = pr.base_axes.iter().cloned().collect();
    let mut var: Vec<Option<ParamRef>> = vec![None; n];
    for m in ctx.model.motions() {
        let (at, k) = (m.at, m.at.kind());
        if matches!(at, ParamRef::Base(_)) {
            continue;
        }
        let label = frame_label(at);
        if let Some(i) = m.reading {
            var[i] = Some(at);
        }
        if ctx.is_free(at) || m.reading.is_some() {
            axes.insert(at, axis_of(&f, k));
        }
        match (k.is_rotation(), m.reading) {
            (true, Some(i)) => {
                let angle = code.add(&format!("th{label}"), &ctx.in_walk(at), &u[i]);
                let (s, c) = code.sin_cos(&label, &angle);
                rotate(&mut code, &mut f, &label, k, &s, &c);
            }
            (true, None) => {
                let (s, c) = pr.angles.get(&at).cloned().unwrap_or_else(|| {
                    let (s, c) = sin_cos_exact(ctx.model.value(at));
                    (Sym::C(s), Sym::C(c))
                });
                rotate(&mut code, &mut f, &label, k, &s, &c);
            }
            (false, Some(i)) => {
                let t = code.add(&format!("r{label}"), &ctx.in_walk(at), &u[i]);
                translate(&mut code, &mut f, &label, k, &t);
            }
            (false, None) => translate(&mut code, &mut f, &label, k, &ctx.in_walk(at)),
        }
    }
    Walk {
        code,
        frame: f,
        axes,
        var: var
            .into_iter()
            .map(|m| m.expect("each reading drives its joint variable"))
            .collect(),
        twists: HashMap::new(),
    }
}

fn pose_expr(f: &Frame) -> TokenStream {
    let e = |s: &Sym| s.expr();
    let [x, y, z] = &f.cols;
    let (x0, x1, x2, y0, y1, y2, z0, z1, z2) = (
        e(&x[0]),
        e(&x[1]),
        e(&x[2]),
        e(&y[0]),
        e(&y[1]),
        e(&y[2]),
        e(&z[0]),
        e(&z[1]),
        e(&z[2]),
    );
    let (p0, p1, p2) = (e(&f.p[0]), e(&f.p[1]), e(&f.p[2]));
    quote! {
        ::etalon::Pose::from_parts(
            ::etalon::nalgebra::Matrix3::new(#x0, #y0, #z0, #x1, #y1, #z1, #x2, #y2, #z2),
            ::etalon::nalgebra::Vector3::new(#p0, #p1, #p2),
        )
    }
}

fn column_stmt(k: usize, col: &[Sym; 6]) -> TokenStream {
    let e = col.iter().map(Sym::expr);
    let k = index(k);
    quote!(jac[#k] = [#(#e),*];)
}

/// An index as written by hand: `8`, not `8usize`.
pub(crate) fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// Reading `k`: `q[k]`.
fn reading(k: usize) -> TokenStream {
    let k = index(k);
    quote!(q[#k])
}

/// The local a free parameter is bound to: its name with `_` for `.`
/// (`j2.gear` is `j2_gear`).
fn param_ident(name: &str) -> Ident {
    let id: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    Ident::new(&id, Span::call_site())
}

/// Every identifier `ts` names, at any depth.
fn idents(ts: TokenStream, out: &mut HashSet<String>) {
    for t in ts {
        match t {
            TokenTree::Ident(i) => {
                out.insert(i.to_string());
            }
            TokenTree::Group(g) => idents(g.stream(), out),
            _ => {}
        }
    }
}

/// `body` after the bindings of the free parameters it uses, in vector
/// order: `let j2_gear: f64 = c.xi[8];`.
fn bound(names: &[Ident], body: TokenStream) -> TokenStream {
    let mut used = HashSet::new();
    idents(body.clone(), &mut used);
    let lets = names
        .iter()
        .enumerate()
        .filter(|(_, id)| used.contains(&id.to_string()))
        .map(|(i, id)| {
            let i = index(i);
            quote!(let #id: f64 = c.xi[#i];)
        });
    quote!(#(#lets)* #body)
}

/// The walk's statements rewritten for four configurations at once: the
/// bindings lose their `f64` (a value of the readings becomes
/// `F64x4`, one of the parameters alone stays `f64`, by inference) and
/// `sin_cos` becomes the lane-wise one. Both are written by [`Code`]
/// in exactly these forms.
fn to_lanes(ts: TokenStream) -> TokenStream {
    use proc_macro2::TokenTree;
    let tokens: Vec<TokenTree> = ts.into_iter().collect();
    let mut out = Vec::with_capacity(tokens.len());
    let mut i = 0;
    while i < tokens.len() {
        let t = &tokens[i];
        let is = |k: usize, s: &str| match tokens.get(k) {
            Some(TokenTree::Ident(id)) => id == s,
            Some(TokenTree::Punct(p)) => p.as_char().to_string() == s,
            _ => false,
        };
        match t {
            // `let x: f64 =` -> `let x =`
            TokenTree::Ident(id) if id == "let" && is(i + 2, ":") && is(i + 3, "f64") && is(i + 4, "=") => {
                out.push(t.clone());
                out.push(tokens[i + 1].clone());
                i += 4;
                continue;
            }
            TokenTree::Ident(id) if id == "sin_cos" && i >= 3 && is(i - 3, "__private") => {
                out.push(TokenTree::Ident(Ident::new("lanes_sin_cos", id.span())));
            }
            TokenTree::Group(g) => {
                let mut ng = proc_macro2::Group::new(g.delimiter(), to_lanes(g.stream()));
                ng.set_span(g.span());
                out.push(TokenTree::Group(ng));
            }
            _ => out.push(t.clone()),
        }
        i += 1;
    }
    out.into_iter().collect()
}

/// The generated bodies and their statistics.
pub(crate) struct Generated {
    /// `prepare`'s statements.
    pub prepare: TokenStream,
    /// The prepared struct's cached fields (each named after its local).
    pub fields: Vec<Ident>,
    /// The walk of the chain at the readings, shared by the three
    /// functions: its statements, ending in the frames struct's literal.
    pub frames: TokenStream,
    /// The frames struct's fields: the walk's values a function reads.
    pub frame_fields: Vec<Ident>,
    pub pose: TokenStream,
    /// The walk for four configurations at once, ending in the lane frames
    /// struct's literal (the values the pose reads).
    pub frames_lanes: TokenStream,
    /// The lane frames struct's fields.
    pub lane_fields: Vec<Ident>,
    /// `poses`: configurations four at a time through the lane walk.
    pub poses: TokenStream,
    pub param_jacobian: TokenStream,
    pub joint_jacobian: TokenStream,
    pub stats: Stats,
}

/// What a function adds to the shared walk: its statements after the walk's
/// (`walked` of them), its Jacobian columns and the pose.
fn after_walk(w: &Walk, walked: usize, cols: &[TokenStream]) -> TokenStream {
    let stmts = &w.code.stmts[walked..];
    let pose = pose_expr(&w.frame);
    quote!(#(#stmts)* #(#cols)* #pose)
}

impl Generated {
    pub fn new(model: &Model, frames_type: &Ident, lanes_type: &Ident) -> Generated {
        let ctx = Ctx {
            model,
            free: model.free_params().enumerate().map(|(i, p)| (p.at, i)).collect(),
            names: model.free_params().map(|p| param_ident(&p.name)).collect(),
            moving: model.moving_joints(),
            coupling: model.coupling_matrix(),
        };
        let pr = prepare(&ctx);
        let prepare_stmts = &pr.code.stmts;
        let prepare_ts = quote!(#(#prepare_stmts)*);

        // The walk, the same statements in each function: emitted once.
        let shared = walk(&ctx, &pr);
        let (fk_sin_cos, fk_ops) = (shared.code.sin_cos_calls, shared.code.ops);
        let walked = shared.code.stmts.len();

        // Pose only.
        let pose = after_walk(&shared, walked, &[]);

        // Pose and parameter Jacobian: the shared walk, then its columns.
        let mut w = shared.clone();
        let mut cols = Vec::new();
        for (index, p) in model.free_params().enumerate() {
            let col = match p.at {
                ParamRef::Joint(j, ParamKind::Gear) => {
                    let k = model.joints[j].reading.expect("a gear belongs to a moving joint");
                    let scale: Vec<Sym> = (0..ctx.moving.len())
                        .map(|i| {
                            w.code.mul(
                                &format!("cq{}_{}", i + 1, k + 1),
                                &Sym::C(ctx.coupling[i][k]),
                                &Sym::var(reading(k)),
                            )
                        })
                        .collect();
                    w.combine(&format!("k{}", k + 1), &scale)
                }
                at => w.twist(at),
            };
            cols.push(column_stmt(index, &col));
        }
        let jacobian_ops = w.code.ops;
        let param_jacobian = after_walk(&w, walked, &cols);

        // Pose and joint Jacobian.
        let mut w = shared.clone();
        let mut cols = Vec::new();
        for k in 0..ctx.moving.len() {
            let gear = ctx.in_walk(ParamRef::Joint(ctx.moving[k], ParamKind::Gear));
            let scale: Vec<Sym> = (0..ctx.moving.len())
                .map(|i| {
                    w.code
                        .mul(&format!("ck{}_{}", i + 1, k + 1), &Sym::C(ctx.coupling[i][k]), &gear)
                })
                .collect();
            let col = w.combine(&format!("jq{}", k + 1), &scale);
            cols.push(column_stmt(k, &col));
        }
        let joint_jacobian = after_walk(&w, walked, &cols);

        // The frames struct holds the walk's values some function reads
        // after it; each function takes those it reads.
        let reads = |body: &TokenStream| {
            let mut used = HashSet::new();
            idents(body.clone(), &mut used);
            used
        };
        let read: Vec<HashSet<String>> = [&pose, &param_jacobian, &joint_jacobian].map(reads).into();
        let frame_fields: Vec<Ident> = shared
            .code
            .names
            .iter()
            .filter(|id| read.iter().any(|r| r.contains(&id.to_string())))
            .cloned()
            .collect();
        let taking = |used: &HashSet<String>, body: TokenStream| {
            let taken = frame_fields.iter().filter(|id| used.contains(&id.to_string()));
            bound(
                &ctx.names,
                quote!(let #frames_type { #(#taken,)* .. } = c.frames(q); #body),
            )
        };
        let walk_stmts = &shared.code.stmts;
        let frames = bound(&ctx.names, quote!(#(#walk_stmts)* #frames_type { #(#frame_fields),* }));

        // Four configurations at once: the same walk on lanes, the values
        // the pose reads, then the pose of each lane from its values.
        let lane_fields: Vec<Ident> = frame_fields
            .iter()
            .filter(|id| read[0].contains(&id.to_string()))
            .cloned()
            .collect();
        let lane_walk = to_lanes(quote!(#(#walk_stmts)*));
        let frames_lanes = bound(
            &ctx.names,
            quote!(#lane_walk #lanes_type { #(#lane_fields: ::core::convert::Into::into(#lane_fields)),* }),
        );
        let n = index(ctx.moving.len());
        let poses = bound(
            &ctx.names,
            quote! {
                assert_eq!(qs.len(), out.len(), "one output pose per configuration");
                for (qc, oc) in qs.chunks(::etalon::__private::LANES).zip(out.chunks_mut(::etalon::__private::LANES)) {
                    // A short last chunk repeats its last configuration: every
                    // configuration takes the same lane path.
                    let mut q = [::etalon::__private::F64x4::splat(0.0); #n];
                    for (k, lanes) in q.iter_mut().enumerate() {
                        for (l, v) in lanes.0.iter_mut().enumerate() {
                            *v = qc[l.min(qc.len() - 1)][k];
                        }
                    }
                    let #lanes_type { #(#lane_fields),* } = c.frames_lanes(&q);
                    for (l, o) in oc.iter_mut().enumerate() {
                        #(let #lane_fields = #lane_fields.0[l];)*
                        *o = #pose;
                    }
                }
            },
        );

        Generated {
            prepare: prepare_ts,
            stats: Stats {
                fk_sin_cos,
                fk_ops,
                jacobian_ops,
                prepare_sin_cos: pr.code.sin_cos_calls,
                cached: pr.fields.len(),
            },
            fields: pr.fields,
            frames,
            pose: taking(&read[0], pose.clone()),
            frames_lanes,
            lane_fields,
            poses,
            param_jacobian: taking(&read[1], param_jacobian),
            joint_jacobian: taking(&read[2], joint_jacobian),
            frame_fields,
        }
    }
}
