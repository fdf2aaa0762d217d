//! A hash-consed symbolic expression graph.
//!
//! Every expression lives in a [`Graph`] arena and is referred to by an [`Id`]. Structurally
//! equal expressions get the same id (hash consing), so a subexpression that appears in many
//! places (a `sin` of an absolute segment angle, an angular velocity, a lever arm) exists once
//! and is computed once by the emitter.
//!
//! Canonical forms, kept by the constructors:
//!
//! * [`Node::Add`] is `c₀ + Σ cᵢ·tᵢ`: a numeric constant plus terms with numeric coefficients,
//!   terms sorted by id, no term itself an `Add` or a constant, no zero coefficient. A scaled
//!   expression `3·x` is an `Add` with one term.
//! * [`Node::Mul`] is `Π bᵢ^eᵢ` with integer exponents and no numeric coefficient (coefficients
//!   live in the enclosing `Add`); bases sorted by id, no base itself a `Mul`, an `Add` with a
//!   single scaled term, or a constant.
//! * Constants are folded everywhere (`sin(0) = 0`, `2·3 = 6`, `x⁰ = 1`), `√x·√x = x`, and in a
//!   sum `k·R·sin²(a) + k·R·cos²(a)` becomes `k·R` (the Pythagorean identity that collects the
//!   trigonometric structure of rotating planar segments).
//!
//! Products of sums are not multiplied out by the constructors; [`Graph::expand`] does it on
//! request, treating linear forms in the inputs (absolute angles, angular velocities) and
//! parameter-only sums as atoms, so that the structure of planar chains survives.

mod diff;
mod eval;
mod expand;
mod hoist;

pub use eval::Evaluator;
pub use hoist::ConstantPool;

use std::collections::{BTreeMap, HashMap};

/// Index of an expression in its [`Graph`].
pub type Id = u32;

/// An `f64` with a total, hashable identity (`-0.0` is stored as `0.0`; NaN is rejected).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Num(u64);

impl Num {
    /// Wraps a finite or infinite value; panics on NaN, which no canonical expression holds.
    pub fn new(value: f64) -> Self {
        assert!(!value.is_nan(), "NaN constant in a symbolic expression");
        let value = if value == 0.0 { 0.0 } else { value };
        Num(value.to_bits())
    }
    /// The value.
    pub fn get(self) -> f64 {
        f64::from_bits(self.0)
    }
}

/// What a symbol stands for.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum SymbolKind {
    /// A model parameter (segment length, mass, ...), known at run time, constant for a subject.
    Parameter,
    /// Element `index` of the run-time input vector `vector` (e.g. `q`, `qd`).
    Input { vector: String, index: usize },
    /// Hoisted per-subject constant `k[index]`, a parameter-only expression.
    Constant { index: usize },
}

/// A named symbol.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub struct Symbol {
    /// Identifier used in emitted code and in error messages.
    pub name: String,
    /// Parameter or input.
    pub kind: SymbolKind,
}

/// One node of the graph.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// A numeric constant.
    Const(Num),
    /// Symbol number `.0` of the graph's symbol table.
    Sym(u32),
    /// `constant + Σ coefficient·term`.
    Add(Num, Box<[(Id, Num)]>),
    /// `Π base^exponent`.
    Mul(Box<[(Id, i32)]>),
    /// `sin(argument)`.
    Sin(Id),
    /// `cos(argument)`.
    Cos(Id),
    /// `√argument`.
    Sqrt(Id),
}

/// The arena of expressions, with interning and per-node dependency masks.
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
    symbols: Vec<Symbol>,
    symbol_index: HashMap<Symbol, u32>,
    /// For each node, the set of symbols (by number) it depends on, as a bit set.
    depends: Vec<SymbolSet>,
    diff_memo: HashMap<(Id, u32), Id>,
    expand_memo: HashMap<Id, Id>,
    /// Optional human-readable names for nodes (e.g. `s_thigh_r`), used by the emitter.
    names: BTreeMap<Id, String>,
}

/// A small growable bit set of symbol numbers.
#[derive(Clone, Default, PartialEq, Eq, Debug)]
pub struct SymbolSet(Vec<u64>);

impl SymbolSet {
    fn insert(&mut self, bit: u32) {
        let word = (bit / 64) as usize;
        if self.0.len() <= word {
            self.0.resize(word + 1, 0);
        }
        self.0[word] |= 1 << (bit % 64);
    }
    fn union_with(&mut self, other: &SymbolSet) {
        if self.0.len() < other.0.len() {
            self.0.resize(other.0.len(), 0);
        }
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            *a |= *b;
        }
    }
    /// Whether symbol `bit` is in the set.
    pub fn contains(&self, bit: u32) -> bool {
        let word = (bit / 64) as usize;
        word < self.0.len() && self.0[word] & (1 << (bit % 64)) != 0
    }
    /// The symbol numbers in the set, ascending.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.0.iter().enumerate().flat_map(|(w, &bits)| {
            (0..64)
                .filter(move |b| bits & (1u64 << b) != 0)
                .map(move |b| (w * 64 + b) as u32)
        })
    }
}

const ZERO: Id = 0;
const ONE: Id = 1;

impl Default for Graph {
    fn default() -> Self {
        Self::new()
    }
}

impl Graph {
    /// An empty graph holding the constants 0 and 1 (ids 0 and 1).
    pub fn new() -> Self {
        let mut graph = Graph {
            nodes: Vec::new(),
            index: HashMap::new(),
            symbols: Vec::new(),
            symbol_index: HashMap::new(),
            depends: Vec::new(),
            diff_memo: HashMap::new(),
            expand_memo: HashMap::new(),
            names: BTreeMap::new(),
        };
        let zero = graph.intern(Node::Const(Num::new(0.0)));
        let one = graph.intern(Node::Const(Num::new(1.0)));
        debug_assert_eq!((zero, one), (ZERO, ONE));
        graph
    }

    /// Number of nodes in the arena.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the arena is empty (it never is: 0 and 1 are always there).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind `id`.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id as usize]
    }

    /// The symbol table.
    pub fn symbols(&self) -> &[Symbol] {
        &self.symbols
    }

    /// The symbols `id` depends on.
    pub fn dependencies(&self, id: Id) -> &SymbolSet {
        &self.depends[id as usize]
    }

    /// Whether `id` depends on any run-time input (as opposed to parameters only).
    pub fn depends_on_inputs(&self, id: Id) -> bool {
        self.depends[id as usize]
            .iter()
            .any(|s| matches!(self.symbols[s as usize].kind, SymbolKind::Input { .. }))
    }

    /// The id of `node` if the graph holds it.
    pub fn index_of(&self, node: &Node) -> Option<Id> {
        self.index.get(node).copied()
    }

    /// Gives `id` a human-readable name for emission (first name wins).
    pub fn set_name(&mut self, id: Id, name: impl Into<String>) {
        if matches!(self.node(id), Node::Const(_) | Node::Sym(_)) {
            return;
        }
        self.names.entry(id).or_insert_with(|| name.into());
    }

    /// The name given to `id`, if any.
    pub fn name(&self, id: Id) -> Option<&str> {
        self.names.get(&id).map(String::as_str)
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let mut deps = SymbolSet::default();
        match &node {
            Node::Const(_) => {}
            Node::Sym(s) => deps.insert(*s),
            Node::Add(_, terms) => terms
                .iter()
                .for_each(|(t, _)| deps.union_with(&self.depends[*t as usize])),
            Node::Mul(factors) => factors
                .iter()
                .for_each(|(b, _)| deps.union_with(&self.depends[*b as usize])),
            Node::Sin(a) | Node::Cos(a) | Node::Sqrt(a) => {
                deps.union_with(&self.depends[*a as usize])
            }
        }
        let id = Id::try_from(self.nodes.len()).expect("expression graph too large");
        self.nodes.push(node.clone());
        self.depends.push(deps);
        self.index.insert(node, id);
        id
    }

    // ----- leaves -------------------------------------------------------------------------

    /// The constant `value`.
    pub fn constant(&mut self, value: f64) -> Id {
        self.intern(Node::Const(Num::new(value)))
    }

    /// The constant 0.
    pub fn zero(&self) -> Id {
        ZERO
    }

    /// The constant 1.
    pub fn one(&self) -> Id {
        ONE
    }

    /// The symbol `symbol` (created on first use).
    pub fn symbol(&mut self, symbol: Symbol) -> Id {
        let number = match self.symbol_index.get(&symbol) {
            Some(&n) => n,
            None => {
                let n = u32::try_from(self.symbols.len()).expect("too many symbols");
                self.symbols.push(symbol.clone());
                self.symbol_index.insert(symbol, n);
                n
            }
        };
        self.intern(Node::Sym(number))
    }

    /// A parameter symbol named `name`.
    pub fn parameter(&mut self, name: &str) -> Id {
        self.symbol(Symbol {
            name: name.to_string(),
            kind: SymbolKind::Parameter,
        })
    }

    /// Element `index` of input vector `vector`.
    pub fn input(&mut self, vector: &str, index: usize) -> Id {
        self.symbol(Symbol {
            name: format!("{vector}[{index}]"),
            kind: SymbolKind::Input {
                vector: vector.to_string(),
                index,
            },
        })
    }

    /// The numeric value of `id` if it is a constant.
    pub fn as_constant(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(v) => Some(v.get()),
            _ => None,
        }
    }

    // ----- arithmetic ---------------------------------------------------------------------

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        let mut sum = SumBuilder::default();
        sum.push(self, a, 1.0);
        sum.push(self, b, 1.0);
        sum.finish(self)
    }

    /// `a − b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let mut sum = SumBuilder::default();
        sum.push(self, a, 1.0);
        sum.push(self, b, -1.0);
        sum.finish(self)
    }

    /// `−a`.
    pub fn neg(&mut self, a: Id) -> Id {
        self.scale(a, -1.0)
    }

    /// `k·a` for a number `k`.
    pub fn scale(&mut self, a: Id, k: f64) -> Id {
        let mut sum = SumBuilder::default();
        sum.push(self, a, k);
        sum.finish(self)
    }

    /// `Σ terms`.
    pub fn sum(&mut self, terms: &[Id]) -> Id {
        let mut sum = SumBuilder::default();
        for &t in terms {
            sum.push(self, t, 1.0);
        }
        sum.finish(self)
    }

    /// `a·b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        let mut product = ProductBuilder::new();
        product.push(self, a, 1);
        product.push(self, b, 1);
        product.finish(self)
    }

    /// `Π factors`.
    pub fn product(&mut self, factors: &[Id]) -> Id {
        let mut product = ProductBuilder::new();
        for &f in factors {
            product.push(self, f, 1);
        }
        product.finish(self)
    }

    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let mut product = ProductBuilder::new();
        product.push(self, a, 1);
        product.push(self, b, -1);
        product.finish(self)
    }

    /// `a^k` for an integer `k`.
    pub fn powi(&mut self, a: Id, k: i32) -> Id {
        let mut product = ProductBuilder::new();
        product.push(self, a, k);
        product.finish(self)
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: Id) -> Id {
        match self.as_constant(a) {
            Some(v) => self.constant(libm::sin(v)),
            None => match self.split_negation(a) {
                Some(positive) => {
                    let s = self.intern(Node::Sin(positive));
                    self.neg(s)
                }
                None => self.intern(Node::Sin(a)),
            },
        }
    }

    /// `cos(a)`.
    pub fn cos(&mut self, a: Id) -> Id {
        match self.as_constant(a) {
            Some(v) => self.constant(libm::cos(v)),
            None => match self.split_negation(a) {
                Some(positive) => self.intern(Node::Cos(positive)),
                None => self.intern(Node::Cos(a)),
            },
        }
    }

    /// `√a`.
    pub fn sqrt(&mut self, a: Id) -> Id {
        match self.as_constant(a) {
            Some(v) if v >= 0.0 => self.constant(v.sqrt()),
            _ => self.intern(Node::Sqrt(a)),
        }
    }

    /// If `a` is a sum whose leading coefficient is negative (e.g. `−q₃ − q₄`), returns `−a`,
    /// so that `sin(−x) = −sin(x)` and `cos(−x) = cos(x)` share nodes with `x`.
    fn split_negation(&mut self, a: Id) -> Option<Id> {
        match self.node(a) {
            Node::Add(c, terms) if terms[0].1.get() < 0.0 && c.get() <= 0.0 => Some(self.neg(a)),
            _ => None,
        }
    }

    /// The terms of `id` seen as a sum: `(constant, [(term, coefficient)])`.
    pub fn as_sum(&self, id: Id) -> (f64, Vec<(Id, f64)>) {
        match self.node(id) {
            Node::Const(v) => (v.get(), Vec::new()),
            Node::Add(c, terms) => (c.get(), terms.iter().map(|&(t, k)| (t, k.get())).collect()),
            _ => (0.0, vec![(id, 1.0)]),
        }
    }

    /// The factors of a product node (`[(id, 1)]` for anything else).
    pub fn as_product(&self, id: Id) -> Vec<(Id, i32)> {
        match self.node(id) {
            Node::Mul(factors) => factors.to_vec(),
            _ => vec![(id, 1)],
        }
    }

    /// Whether `id` is a linear form `c₀ + Σ cᵢ·sᵢ` in input symbols only (an absolute angle
    /// or an angular velocity of a planar chain).
    pub fn is_linear_form_in_inputs(&self, id: Id) -> bool {
        match self.node(id) {
            Node::Add(_, terms) => terms.iter().all(|(t, _)| {
                matches!(self.node(*t), Node::Sym(s)
                    if matches!(self.symbols[*s as usize].kind, SymbolKind::Input { .. }))
            }),
            _ => false,
        }
    }
}

/// Accumulates `constant + Σ coefficient·term` and builds the canonical `Add`.
#[derive(Default)]
struct SumBuilder {
    constant: f64,
    terms: BTreeMap<Id, f64>,
}

impl SumBuilder {
    fn push(&mut self, graph: &Graph, id: Id, k: f64) {
        if k == 0.0 {
            return;
        }
        match graph.node(id) {
            Node::Const(v) => self.constant += k * v.get(),
            Node::Add(c, terms) => {
                self.constant += k * c.get();
                for &(t, kt) in terms.iter() {
                    *self.terms.entry(t).or_insert(0.0) += k * kt.get();
                }
            }
            _ => *self.terms.entry(id).or_insert(0.0) += k,
        }
    }

    fn finish(mut self, graph: &mut Graph) -> Id {
        self.terms.retain(|_, k| *k != 0.0);
        self.collect_pythagorean(graph);
        if self.terms.is_empty() {
            return graph.constant(self.constant);
        }
        if self.constant == 0.0 && self.terms.len() == 1 {
            let (&t, &k) = self.terms.iter().next().expect("one term");
            if k == 1.0 {
                return t;
            }
        }
        let terms: Box<[(Id, Num)]> = self.terms.iter().map(|(&t, &k)| (t, Num::new(k))).collect();
        graph.intern(Node::Add(Num::new(self.constant), terms))
    }

    /// Replaces pairs `k·R·sin²(a)` and `k·R·cos²(a)` by `k·R`, until none is left.
    fn collect_pythagorean(&mut self, graph: &mut Graph) {
        loop {
            let mut replacement = None;
            'search: for (&term, &k) in &self.terms {
                let factors = graph.as_product(term);
                for (position, &(base, exponent)) in factors.iter().enumerate() {
                    let Node::Sin(argument) = *graph.node(base) else {
                        continue;
                    };
                    if exponent != 2 {
                        continue;
                    }
                    let Some(&cos) = graph.index.get(&Node::Cos(argument)) else {
                        continue;
                    };
                    let mut rest: Vec<(Id, i32)> = factors.clone();
                    rest.remove(position);
                    let mut partner = rest.clone();
                    partner.push((cos, 2));
                    let partner_id = build_product(graph, &partner);
                    if self.terms.get(&partner_id) == Some(&k) {
                        let rest_id = build_product(graph, &rest);
                        replacement = Some((term, partner_id, rest_id, k));
                        break 'search;
                    }
                }
            }
            let Some((term, partner, rest, k)) = replacement else {
                return;
            };
            self.terms.remove(&term);
            self.terms.remove(&partner);
            self.push(graph, rest, k);
            self.terms.retain(|_, k| *k != 0.0);
        }
    }
}

/// Builds the canonical product of already-canonical factors (no coefficient arises).
fn build_product(graph: &mut Graph, factors: &[(Id, i32)]) -> Id {
    let mut product = ProductBuilder::new();
    for &(b, e) in factors {
        product.push(graph, b, e);
    }
    product.finish(graph)
}

/// Accumulates `coefficient·Π base^exponent` and builds the canonical form.
struct ProductBuilder {
    coefficient: f64,
    factors: BTreeMap<Id, i32>,
}

impl ProductBuilder {
    fn new() -> Self {
        ProductBuilder {
            coefficient: 1.0,
            factors: BTreeMap::new(),
        }
    }

    fn push(&mut self, graph: &Graph, id: Id, exponent: i32) {
        if exponent == 0 {
            return;
        }
        match graph.node(id) {
            Node::Const(v) => self.coefficient *= v.get().powi(exponent),
            Node::Add(c, terms) if c.get() == 0.0 && terms.len() == 1 => {
                let (t, k) = terms[0];
                self.coefficient *= k.get().powi(exponent);
                self.push(graph, t, exponent);
            }
            Node::Mul(factors) => {
                for &(b, e) in factors.iter() {
                    *self.factors.entry(b).or_insert(0) += e * exponent;
                }
            }
            _ => *self.factors.entry(id).or_insert(0) += exponent,
        }
    }

    fn finish(mut self, graph: &mut Graph) -> Id {
        // √y·√y = y: move even powers of square roots onto their radicands.
        let roots: Vec<(Id, i32)> = self
            .factors
            .iter()
            .filter(|&(&b, &e)| matches!(graph.node(b), Node::Sqrt(_)) && e.abs() >= 2)
            .map(|(&b, &e)| (b, e))
            .collect();
        for (root, exponent) in roots {
            let Node::Sqrt(radicand) = *graph.node(root) else {
                unreachable!()
            };
            let whole = exponent / 2;
            self.factors.insert(root, exponent - 2 * whole);
            self.push(graph, radicand, whole);
        }
        self.factors.retain(|_, e| *e != 0);
        if self.coefficient == 0.0 {
            return ZERO;
        }
        let core = if self.factors.is_empty() {
            ONE
        } else if self.factors.len() == 1 && *self.factors.values().next().unwrap() == 1 {
            *self.factors.keys().next().unwrap()
        } else {
            let factors: Box<[(Id, i32)]> = self.factors.iter().map(|(&b, &e)| (b, e)).collect();
            graph.intern(Node::Mul(factors))
        };
        if self.coefficient == 1.0 {
            core
        } else if core == ONE {
            graph.constant(self.coefficient)
        } else {
            graph.intern(Node::Add(
                Num::new(0.0),
                Box::new([(core, Num::new(self.coefficient))]),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_equal_expressions() {
        let mut g = Graph::new();
        let x = g.input("q", 0);
        let y = g.input("q", 1);
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let s1 = g.sin(a);
        let s2 = g.sin(b);
        assert_eq!(s1, s2);
    }

    #[test]
    fn constants_fold_and_like_terms_collect() {
        let mut g = Graph::new();
        let x = g.input("q", 0);
        let two = g.constant(2.0);
        let three = g.constant(3.0);
        let six = g.mul(two, three);
        assert_eq!(g.as_constant(six), Some(6.0));
        let two_x = g.mul(two, x);
        let three_x = g.mul(x, three);
        let five_x = g.add(two_x, three_x);
        assert_eq!(g.as_sum(five_x), (0.0, vec![(x, 5.0)]));
        let zero = g.sub(five_x, five_x);
        assert_eq!(zero, g.zero());
        let x_sq = g.mul(x, x);
        let back = g.div(x_sq, x);
        assert_eq!(back, x);
    }

    #[test]
    fn pythagorean_identity_collects() {
        let mut g = Graph::new();
        let q0 = g.input("q", 0);
        let q1 = g.input("q", 1);
        let angle = g.add(q0, q1);
        let s = g.sin(angle);
        let c = g.cos(angle);
        let m = g.parameter("m");
        let s2 = g.powi(s, 2);
        let c2 = g.powi(c, 2);
        let a = g.product(&[m, s2]);
        let a = g.scale(a, 3.0);
        let b = g.product(&[c2, m]);
        let b = g.scale(b, 3.0);
        let sum = g.add(a, b);
        let expected = g.scale(m, 3.0);
        assert_eq!(sum, expected);
    }

    #[test]
    fn odd_and_even_trig_symmetry() {
        let mut g = Graph::new();
        let q0 = g.input("q", 0);
        let minus = g.neg(q0);
        let s = g.sin(minus);
        let s0 = g.sin(q0);
        let expected = g.neg(s0);
        assert_eq!(s, expected);
        let c = g.cos(minus);
        let c0 = g.cos(q0);
        assert_eq!(c, c0);
    }

    #[test]
    fn square_roots_square_away() {
        let mut g = Graph::new();
        let x = g.parameter("x");
        let r = g.sqrt(x);
        let rr = g.mul(r, r);
        assert_eq!(rr, x);
    }
}
