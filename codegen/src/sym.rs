//! A tiny symbolic scalar: either a constant known at compile time or a
//! runtime expression. Products and sums fold constants, so a fixed alpha of
//! 90 degrees becomes an axis permutation with no arithmetic at all.

use std::collections::HashSet;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

/// A scalar of the generated code.
#[derive(Clone, Debug)]
pub enum Sym {
    /// Known at compile time.
    C(f64),
    /// A runtime expression (an identifier or a field), possibly negated.
    V {
        /// The expression.
        e: TokenStream,
        /// Whether the value is `-e`.
        neg: bool,
    },
}

impl Sym {
    /// A runtime expression.
    pub fn var(e: TokenStream) -> Sym {
        Sym::V { e, neg: false }
    }

    /// The negated value (free: flips a sign).
    pub fn neg(&self) -> Sym {
        match self {
            Sym::C(c) => Sym::C(-c),
            Sym::V { e, neg } => Sym::V {
                e: e.clone(),
                neg: !neg,
            },
        }
    }

    /// The value as an expression (a negation needs no parentheses: unary
    /// minus binds tighter than any operator the generated code uses).
    pub fn expr(&self) -> TokenStream {
        match self {
            Sym::C(c) => lit(*c),
            Sym::V { e, neg: false } => e.clone(),
            Sym::V { e, neg: true } => quote!(-#e),
        }
    }

    /// Whether this is the constant zero.
    pub fn is_zero(&self) -> bool {
        matches!(self, Sym::C(c) if *c == 0.0)
    }
}

/// An `f64` literal that reads back to exactly `v`.
pub fn lit(v: f64) -> TokenStream {
    let l = Literal::f64_suffixed(v.abs());
    if v.is_sign_negative() && v != 0.0 {
        quote!(-#l)
    } else {
        quote!(#l)
    }
}

/// Statements of one generated function.
#[derive(Clone)]
pub struct Code {
    /// `let` statements in order.
    pub stmts: Vec<TokenStream>,
    /// Number of `sin_cos` calls emitted.
    pub sin_cos_calls: usize,
    /// Number of bound arithmetic expressions emitted.
    pub ops: usize,
    /// The locals bound, in order.
    pub names: Vec<Ident>,
    /// Names bound so far (a name asked for twice gets a numbered suffix).
    used: HashSet<String>,
}

impl Default for Code {
    fn default() -> Self {
        Code::new()
    }
}

impl Code {
    /// An empty function body.
    pub fn new() -> Code {
        Code {
            stmts: Vec::new(),
            sin_cos_calls: 0,
            ops: 0,
            names: Vec::new(),
            used: HashSet::new(),
        }
    }

    /// A new local called `name` (or `name_2`, ... where taken).
    fn fresh(&mut self, name: &str) -> Ident {
        let mut n = name.to_string();
        let mut k = 1;
        while !self.used.insert(n.clone()) {
            k += 1;
            n = format!("{name}_{k}");
        }
        let id = Ident::new(&n, Span::call_site());
        self.names.push(id.clone());
        id
    }

    /// Binds an expression to a new local called `name`.
    pub fn bind(&mut self, name: &str, e: TokenStream) -> Sym {
        let id = self.fresh(name);
        self.ops += 1;
        self.stmts.push(quote!(let #id: f64 = #e;));
        Sym::var(quote!(#id))
    }

    /// `sum(a_i * b_i)` with constants folded; binds a local `name` only
    /// where arithmetic remains.
    pub fn sop(&mut self, name: &str, terms: &[(Sym, Sym)]) -> Sym {
        let mut konst = 0.0;
        // (coefficient, runtime factors)
        let mut parts: Vec<(f64, Vec<TokenStream>)> = Vec::new();
        for (a, b) in terms {
            match (a, b) {
                (Sym::C(x), Sym::C(y)) => konst += x * y,
                (Sym::C(x), Sym::V { e, neg }) | (Sym::V { e, neg }, Sym::C(x)) => {
                    if *x != 0.0 {
                        parts.push((if *neg { -x } else { *x }, vec![e.clone()]));
                    }
                }
                (Sym::V { e: ea, neg: na }, Sym::V { e: eb, neg: nb }) => {
                    parts.push((if na ^ nb { -1.0 } else { 1.0 }, vec![ea.clone(), eb.clone()]));
                }
            }
        }
        match parts.as_slice() {
            [] => return Sym::C(konst),
            [(c, f)] if konst == 0.0 && c.abs() == 1.0 && f.len() == 1 => {
                return Sym::V {
                    e: f[0].clone(),
                    neg: *c < 0.0,
                };
            }
            _ => {}
        }
        let mut e = TokenStream::new();
        for (i, (c, f)) in parts.iter().enumerate() {
            let mag = c.abs();
            let prod = if mag == 1.0 {
                quote!(#(#f)*)
            } else {
                let l = Literal::f64_suffixed(mag);
                quote!(#l * #(#f)*)
            };
            // `a * b` for two runtime factors.
            let prod = if f.len() == 2 && mag == 1.0 {
                let (x, y) = (&f[0], &f[1]);
                quote!(#x * #y)
            } else if f.len() == 2 {
                let (x, y) = (&f[0], &f[1]);
                let l = Literal::f64_suffixed(mag);
                quote!(#l * #x * #y)
            } else {
                prod
            };
            match (i, *c < 0.0) {
                (0, false) => e.extend(prod),
                (0, true) => e.extend(quote!(-#prod)),
                (_, false) => e.extend(quote!(+ #prod)),
                (_, true) => e.extend(quote!(- #prod)),
            }
        }
        if konst != 0.0 {
            let l = Literal::f64_suffixed(konst.abs());
            if konst < 0.0 {
                e.extend(quote!(- #l))
            } else {
                e.extend(quote!(+ #l))
            }
        }
        self.bind(name, e)
    }

    /// `a + b`, bound to `name`.
    pub fn add(&mut self, name: &str, a: &Sym, b: &Sym) -> Sym {
        self.sop(name, &[(Sym::C(1.0), a.clone()), (Sym::C(1.0), b.clone())])
    }

    /// `a - b`, bound to `name`.
    pub fn sub(&mut self, name: &str, a: &Sym, b: &Sym) -> Sym {
        self.sop(name, &[(Sym::C(1.0), a.clone()), (Sym::C(-1.0), b.clone())])
    }

    /// `a * b`, bound to `name`.
    pub fn mul(&mut self, name: &str, a: &Sym, b: &Sym) -> Sym {
        self.sop(name, &[(a.clone(), b.clone())])
    }

    /// `(sin, cos)` of an angle, bound to `s{name}` and `c{name}`; a
    /// constant is folded (exactly at quarter turns).
    pub fn sin_cos(&mut self, name: &str, angle: &Sym) -> (Sym, Sym) {
        if let Sym::C(a) = angle {
            let (s, c) = etalon_model::trig::sin_cos_exact(*a);
            return (Sym::C(s), Sym::C(c));
        }
        let s = self.fresh(&format!("s{name}"));
        let c = self.fresh(&format!("c{name}"));
        let e = angle.expr();
        self.sin_cos_calls += 1;
        // Through etalon's shim: std's sin_cos, or libm's without std.
        self.stmts
            .push(quote!(let (#s, #c) = ::etalon::__private::sin_cos(#e);));
        (Sym::var(quote!(#s)), Sym::var(quote!(#c)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(code: &Code, s: &Sym) -> String {
        let stmts = &code.stmts;
        let e = s.expr();
        quote!(#(#stmts)* #e).to_string()
    }

    #[test]
    fn folds_zero_one_and_signs() {
        let mut c = Code::new();
        let x = Sym::var(quote!(x));
        let y = Sym::var(quote!(y));
        let r = c.sop("a", &[(Sym::C(0.0), x.clone()), (Sym::C(1.0), y.clone())]);
        assert_eq!(text(&c, &r), "y");
        let r = c.sop("a", &[(Sym::C(-1.0), x.clone())]);
        assert_eq!(r.expr().to_string(), "- x");
        assert!(c.stmts.is_empty());
        let r = c.sop("a", &[(Sym::C(2.0), Sym::C(3.0)), (Sym::C(0.5), Sym::C(2.0))]);
        assert!(matches!(r, Sym::C(v) if v == 7.0));
        let r = c.sop("a", &[(x.neg(), y.clone()), (Sym::C(0.5), x.clone())]);
        assert_eq!(c.stmts.len(), 1);
        assert_eq!(text(&c, &r), "let a : f64 = - x * y + 0.5f64 * x ; a");
        // A name asked for again gets a suffix.
        let r = c.sop("a", &[(x.clone(), y.clone())]);
        assert_eq!(r.expr().to_string(), "a_2");
    }

    #[test]
    fn literals_round_trip() {
        for v in [0.1, -0.45, 1e-300, 123456.789, -0.0] {
            let t = lit(v).to_string().replace(['(', ')', ' '], "").replace("f64", "");
            assert_eq!(t.parse::<f64>().unwrap(), if v == 0.0 { 0.0 } else { v });
        }
    }
}
