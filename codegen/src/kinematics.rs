//! The chain walk that emits the generated functions.
//!
//! The same walk as the interpreted reference (`etalon::Chain`), but over
//! symbolic scalars: constants fold, and every elementary motion's twist is
//! recorded as it passes, so that the parameter Jacobian comes out of the
//! same pass as the pose (`docs/kinematics.md`, section 5).

use std::collections::HashMap;

use proc_macro2::TokenStream;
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

#[derive(Clone)]
enum Motion {
    Rot { axis: V3, point: V3 },
    Trans { axis: V3 },
}

fn local_axis(kind: ParamKind) -> usize {
    match kind {
        ParamKind::Alpha | ParamKind::D => 0,
        ParamKind::Beta => 1,
        _ => 2,
    }
}

fn motion(f: &Frame, kind: ParamKind) -> Motion {
    let axis = f.cols[local_axis(kind)].clone();
    match kind {
        ParamKind::B | ParamKind::D | ParamKind::R => Motion::Trans { axis },
        _ => Motion::Rot {
            axis,
            point: f.p.clone(),
        },
    }
}

/// Right-multiplies `f` by the rotation of `kind` with sine `s`, cosine `c`.
fn rotate(code: &mut Code, f: &mut Frame, kind: ParamKind, s: &Sym, c: &Sym) {
    // About axis a, the two other columns (u, v) turn: u' = c u + s v,
    // v' = c v - s u, with (u, v) = (y, z) for x, (z, x) for y, (x, y) for z.
    let (iu, iv) = match local_axis(kind) {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let (u, v) = (f.cols[iu].clone(), f.cols[iv].clone());
    let nu: V3 = std::array::from_fn(|r| code.sop(&[(c.clone(), u[r].clone()), (s.clone(), v[r].clone())]));
    let nv: V3 = std::array::from_fn(|r| code.sop(&[(c.clone(), v[r].clone()), (s.neg(), u[r].clone())]));
    f.cols[iu] = nu;
    f.cols[iv] = nv;
}

fn translate(code: &mut Code, f: &mut Frame, kind: ParamKind, t: &Sym) {
    let a = f.cols[local_axis(kind)].clone();
    f.p = std::array::from_fn(|r| code.sop(&[(Sym::C(1.0), f.p[r].clone()), (t.clone(), a[r].clone())]));
}

fn is_rotation(kind: ParamKind) -> bool {
    matches!(
        kind,
        ParamKind::Gamma | ParamKind::Alpha | ParamKind::Theta | ParamKind::Beta
    )
}

struct Ctx<'m> {
    model: &'m Model,
    free: HashMap<ParamRef, usize>,
    moving: Vec<usize>,
    coupling: Vec<Vec<f64>>,
}

impl Ctx<'_> {
    fn is_free(&self, at: ParamRef) -> bool {
        self.free.contains_key(&at)
    }

    /// The parameter's value in `prepare` (reads `xi`).
    fn val_a(&self, at: ParamRef) -> Sym {
        match self.free.get(&at) {
            Some(&i) => Sym::var(quote!(xi[#i])),
            None => Sym::C(self.model.value(at)),
        }
    }

    /// The parameter's value in the per-reading functions (reads `c.xi`).
    fn val_b(&self, at: ParamRef) -> Sym {
        match self.free.get(&at) {
            Some(&i) => Sym::var(quote!(c.xi[#i])),
            None => Sym::C(self.model.value(at)),
        }
    }

    /// The elementary motions of each part, in chain order.
    fn joint_kinds(&self, j: usize) -> Vec<ParamKind> {
        let mut k = Vec::with_capacity(5);
        if self.model.joints[j].beta.is_some() {
            k.push(ParamKind::Beta);
        }
        k.extend([ParamKind::Alpha, ParamKind::D, ParamKind::Theta, ParamKind::R]);
        k
    }

    fn variable_reading(&self, j: usize, kind: ParamKind) -> Option<usize> {
        let jt = &self.model.joints[j];
        jt.reading.filter(|_| jt.sigma.variable() == Some(kind))
    }
}

/// What `prepare` hands to the per-reading functions.
struct Prepared {
    code: Code,
    exports: Vec<TokenStream>,
    slots: usize,
    base: Frame,
    base_motions: Vec<(ParamRef, Motion)>,
    /// (sin, cos) of every angle that does not move with a reading.
    angles: HashMap<ParamRef, (Sym, Sym)>,
}

impl Prepared {
    fn export(&mut self, s: &Sym) -> Sym {
        match s {
            Sym::C(_) => s.clone(),
            Sym::V { .. } => {
                let i = self.slots;
                self.slots += 1;
                let e = s.expr();
                self.exports.push(quote!(v[#i] = #e;));
                Sym::var(quote!(c.v[#i]))
            }
        }
    }

    fn export3(&mut self, v: &V3) -> V3 {
        std::array::from_fn(|r| self.export(&v[r]))
    }

    fn export_motion(&mut self, m: &Motion) -> Motion {
        match m {
            Motion::Rot { axis, point } => Motion::Rot {
                axis: self.export3(axis),
                point: self.export3(point),
            },
            Motion::Trans { axis } => Motion::Trans {
                axis: self.export3(axis),
            },
        }
    }
}

fn prepare(ctx: &Ctx) -> Prepared {
    let mut pr = Prepared {
        code: Code::new(),
        exports: Vec::new(),
        slots: 0,
        base: Frame::identity(),
        base_motions: Vec::new(),
        angles: HashMap::new(),
    };
    // The base frame is a constant of xi: walk it here, once.
    let mut f = Frame::identity();
    let mut motions = Vec::new();
    for k in ParamKind::FRAME6 {
        let at = ParamRef::Base(k);
        if ctx.is_free(at) {
            motions.push((at, motion(&f, k)));
        }
        let v = ctx.val_a(at);
        if is_rotation(k) {
            let (s, c) = pr.code.sin_cos(&v);
            rotate(&mut pr.code, &mut f, k, &s, &c);
        } else {
            translate(&mut pr.code, &mut f, k, &v);
        }
    }
    pr.base = Frame {
        cols: [pr.export3(&f.cols[0]), pr.export3(&f.cols[1]), pr.export3(&f.cols[2])],
        p: pr.export3(&f.p),
    };
    pr.base_motions = motions.iter().map(|(at, m)| (*at, pr.export_motion(m))).collect();
    // Constant angles of the joints and the tool.
    let mut consts: Vec<ParamRef> = Vec::new();
    for j in 0..ctx.model.joints.len() {
        for k in ctx.joint_kinds(j) {
            if is_rotation(k) && ctx.variable_reading(j, k).is_none() {
                consts.push(ParamRef::Joint(j, k));
            }
        }
    }
    consts.extend(
        ParamKind::FRAME6
            .iter()
            .filter(|k| is_rotation(**k))
            .map(|&k| ParamRef::Tool(k)),
    );
    for at in consts {
        let v = ctx.val_a(at);
        let (s, c) = pr.code.sin_cos(&v);
        let sc = (pr.export(&s), pr.export(&c));
        pr.angles.insert(at, sc);
    }
    pr
}

struct Walk {
    code: Code,
    frame: Frame,
    motions: HashMap<ParamRef, Motion>,
    /// Twist of each reading's joint variable.
    var: Vec<Motion>,
}

fn walk(ctx: &Ctx, pr: &Prepared) -> Walk {
    let mut code = Code::new();
    let n = ctx.moving.len();
    // Effective readings u = C diag(K) q.
    let geared: Vec<Sym> = (0..n)
        .map(|k| {
            let gear = ctx.val_b(ParamRef::Joint(ctx.moving[k], ParamKind::Gear));
            code.mul(&gear, &Sym::var(quote!(q[#k])))
        })
        .collect();
    let u: Vec<Sym> = (0..n)
        .map(|i| {
            let terms: Vec<(Sym, Sym)> = (0..n)
                .map(|k| (Sym::C(ctx.coupling[i][k]), geared[k].clone()))
                .collect();
            code.sop(&terms)
        })
        .collect();
    let mut f = pr.base.clone();
    let mut motions: HashMap<ParamRef, Motion> = pr.base_motions.iter().cloned().collect();
    let mut var: Vec<Option<Motion>> = vec![None; n];
    let mut step = |code: &mut Code, f: &mut Frame, at: ParamRef, reading: Option<usize>| {
        let k = at.kind();
        let m = motion(f, k);
        if let Some(i) = reading {
            var[i] = Some(m.clone());
        }
        if ctx.is_free(at) {
            motions.insert(at, m);
        }
        match (is_rotation(k), reading) {
            (true, Some(i)) => {
                let angle = code.add(&ctx.val_b(at), &u[i]);
                let (s, c) = code.sin_cos(&angle);
                rotate(code, f, k, &s, &c);
            }
            (true, None) => {
                let (s, c) = pr.angles.get(&at).cloned().unwrap_or_else(|| {
                    let (s, c) = sin_cos_exact(ctx.model.value(at));
                    (Sym::C(s), Sym::C(c))
                });
                rotate(code, f, k, &s, &c);
            }
            (false, Some(i)) => {
                let t = code.add(&ctx.val_b(at), &u[i]);
                translate(code, f, k, &t);
            }
            (false, None) => translate(code, f, k, &ctx.val_b(at)),
        }
    };
    for j in 0..ctx.model.joints.len() {
        for k in ctx.joint_kinds(j) {
            step(&mut code, &mut f, ParamRef::Joint(j, k), ctx.variable_reading(j, k));
        }
    }
    for k in ParamKind::FRAME6 {
        step(&mut code, &mut f, ParamRef::Tool(k), None);
    }
    Walk {
        code,
        frame: f,
        motions,
        var: var
            .into_iter()
            .map(|m| m.expect("each reading drives its joint variable"))
            .collect(),
    }
}

fn twist(code: &mut Code, m: &Motion, p_e: &V3) -> [Sym; 6] {
    match m {
        Motion::Trans { axis } => [
            axis[0].clone(),
            axis[1].clone(),
            axis[2].clone(),
            Sym::C(0.0),
            Sym::C(0.0),
            Sym::C(0.0),
        ],
        Motion::Rot { axis: a, point } => {
            let d: V3 = std::array::from_fn(|r| code.sub(&p_e[r], &point[r]));
            let cross = |code: &mut Code, i: usize, j: usize| {
                code.sop(&[(a[i].clone(), d[j].clone()), (a[j].neg(), d[i].clone())])
            };
            let v0 = cross(code, 1, 2);
            let v1 = cross(code, 2, 0);
            let v2 = cross(code, 0, 1);
            [v0, v1, v2, a[0].clone(), a[1].clone(), a[2].clone()]
        }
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

fn column_stmt(index: usize, col: &[Sym; 6]) -> TokenStream {
    let e = col.iter().map(Sym::expr);
    quote!(jac[#index] = [#(#e),*];)
}

/// Twists of the reading variables, scaled and summed: `sum_i f(i) var_i`.
fn combine(code: &mut Code, var: &[[Sym; 6]], f: impl Fn(&mut Code, usize) -> Sym) -> [Sym; 6] {
    let scale: Vec<Sym> = (0..var.len()).map(|i| f(code, i)).collect();
    std::array::from_fn(|r| {
        let terms: Vec<(Sym, Sym)> = (0..var.len()).map(|i| (scale[i].clone(), var[i][r].clone())).collect();
        code.sop(&terms)
    })
}

/// The four generated bodies and their statistics.
pub(crate) struct Generated {
    pub prepare: TokenStream,
    pub fk: TokenStream,
    pub param_jacobian: TokenStream,
    pub joint_jacobian: TokenStream,
    pub slots: usize,
    pub stats: Stats,
}

impl Generated {
    pub fn new(model: &Model) -> Generated {
        let ctx = Ctx {
            model,
            free: model.free_params().enumerate().map(|(i, p)| (p.at, i)).collect(),
            moving: model.moving_joints(),
            coupling: model.coupling_matrix(),
        };
        let pr = prepare(&ctx);
        let prepare_stmts = &pr.code.stmts;
        let exports = &pr.exports;
        let prepare_ts = quote!(#(#prepare_stmts)* #(#exports)*);

        // Pose only.
        let w = walk(&ctx, &pr);
        let (fk_sin_cos, fk_ops) = (w.code.sin_cos_calls, w.code.ops);
        let stmts = &w.code.stmts;
        let pose = pose_expr(&w.frame);
        let fk = quote!(#(#stmts)* #pose);

        // Pose and parameter Jacobian.
        let mut w = walk(&ctx, &pr);
        let p_e = w.frame.p.clone();
        let mut var_twists: Vec<[Sym; 6]> = Vec::new();
        let needs_var = model.free_params().any(|p| p.at.kind() == ParamKind::Gear);
        if needs_var {
            for m in &w.var {
                var_twists.push(twist(&mut w.code, m, &p_e));
            }
        }
        let mut cols = Vec::new();
        for (index, p) in model.free_params().enumerate() {
            let col = match p.at {
                ParamRef::Joint(j, ParamKind::Gear) => {
                    let k = model.joints[j].reading.expect("a gear belongs to a moving joint");
                    let coupling = &ctx.coupling;
                    combine(&mut w.code, &var_twists, |code, i| {
                        code.mul(&Sym::C(coupling[i][k]), &Sym::var(quote!(q[#k])))
                    })
                }
                at => {
                    let m = w.motions.get(&at).cloned().expect("every free parameter is walked");
                    twist(&mut w.code, &m, &p_e)
                }
            };
            cols.push(column_stmt(index, &col));
        }
        let jacobian_ops = w.code.ops;
        let stmts = &w.code.stmts;
        let pose = pose_expr(&w.frame);
        let param_jacobian = quote!(#(#stmts)* #(#cols)* #pose);

        // Pose and joint Jacobian.
        let mut w = walk(&ctx, &pr);
        let p_e = w.frame.p.clone();
        let var: Vec<[Sym; 6]> = w.var.clone().iter().map(|m| twist(&mut w.code, m, &p_e)).collect();
        let mut cols = Vec::new();
        for k in 0..ctx.moving.len() {
            let gear = ctx.val_b(ParamRef::Joint(ctx.moving[k], ParamKind::Gear));
            let coupling = &ctx.coupling;
            let col = combine(&mut w.code, &var, |code, i| code.mul(&Sym::C(coupling[i][k]), &gear));
            cols.push(column_stmt(k, &col));
        }
        let stmts = &w.code.stmts;
        let pose = pose_expr(&w.frame);
        let joint_jacobian = quote!(#(#stmts)* #(#cols)* #pose);

        Generated {
            prepare: prepare_ts,
            fk,
            param_jacobian,
            joint_jacobian,
            slots: pr.slots,
            stats: Stats {
                fk_sin_cos,
                fk_ops,
                jacobian_ops,
                prepare_sin_cos: pr.code.sin_cos_calls,
                cached: pr.slots,
            },
        }
    }
}
