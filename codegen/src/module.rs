//! Assembles the emitted module of one layout: which quantities, in which functions.

use crate::emit::{Function, Input, ModuleEmitter, OpCount, Output, Shape, format_file};
use crate::layout::{Joint, Layout};
use crate::mechanics::Mechanics;
use crate::sym::{ConstantPool, Id};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// What generating a layout produced.
pub struct GeneratedModule {
    /// The formatted Rust source (without the header line).
    pub source: String,
    /// Operation count of each emitted function, in emission order.
    pub op_counts: Vec<(String, OpCount)>,
    /// Number of hoisted per-subject constants.
    pub constant_count: usize,
    /// Number of distinct sin/cos pairs per configuration.
    pub trig_count: usize,
}

fn camel(name: &str) -> String {
    name.split('_')
        .map(|w| {
            let mut c = w.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

fn lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

/// Builds and emits the module for `layout`.
pub fn generate_module(layout: &Layout) -> Result<GeneratedModule, syn::Error> {
    let mut mech = Mechanics::new(layout);
    let n = mech.dof();
    let contact: Vec<usize> = (0..layout.points.len())
        .filter(|&i| layout.points[i].contact)
        .collect();
    let np = contact.len();
    let max_constraints = layout
        .topologies
        .iter()
        .map(|t| t.constraints.len())
        .max()
        .unwrap_or(0);

    let q_in = || Input {
        name: "q".into(),
        len: n,
        doc: "generalised coordinates (m, rad)".into(),
    };
    let qd_in = || Input {
        name: "qd".into(),
        len: n,
        doc: "generalised velocities (m/s, rad/s)".into(),
    };
    let a_in = || Input {
        name: "a".into(),
        len: n,
        doc: "generalised accelerations (m/s², rad/s²)".into(),
    };

    // ---- dynamics ----------------------------------------------------------------------------
    let mass_matrix = mech.mass_matrix();
    let bias = mech.bias.clone();
    let inverse_dynamics = mech.inverse_dynamics.clone();
    let mut dtau_dq = Vec::with_capacity(n * n);
    let mut dtau_dqd = Vec::with_capacity(n * n);
    for i in 0..n {
        dtau_dq.extend(mech.gradient_q(inverse_dynamics[i]));
    }
    for i in 0..n {
        dtau_dqd.extend(mech.gradient_qd(bias[i]));
    }

    // ---- points --------------------------------------------------------------------------------
    let mut point_positions = Vec::new();
    for p in &layout.points {
        let link = layout.link_index(&p.link).expect("validated");
        let pos = mech.point_position(link, &p.position);
        point_positions.push(pos);
    }
    let qd_syms = mech.qd.clone();
    let lambda: Vec<Id> = (0..max_constraints.max(1))
        .map(|i| mech.graph.input("lambda", i))
        .collect();
    let force: Vec<Id> = (0..(2 * np).max(1))
        .map(|i| mech.graph.input("force", i))
        .collect();
    let mut cp_position = Vec::new();
    let mut cp_velocity = Vec::new();
    let mut cp_jacobian = Vec::new();
    let mut cp_jdot = Vec::new();
    let mut cp_dvel_dq = Vec::new();
    let mut jt_force = vec![mech.graph.zero(); n];
    for (r, &pi) in contact.iter().enumerate() {
        for axis in 0..2 {
            let e = point_positions[pi][axis];
            let row = mech.gradient_q(e);
            let v = mech.dot(&row, &qd_syms);
            let jd = mech.jdot_qd(&row);
            cp_position.push(e);
            cp_velocity.push(v);
            cp_dvel_dq.extend(mech.gradient_q(v));
            cp_jdot.push(jd);
            for i in 0..n {
                let t = mech.graph.mul(row[i], force[2 * r + axis]);
                jt_force[i] = mech.graph.add(jt_force[i], t);
            }
            cp_jacobian.extend(row);
        }
    }
    let mut d_jt_force_dq = Vec::with_capacity(n * n);
    for i in 0..n {
        d_jt_force_dq.extend(mech.gradient_q(jt_force[i]));
    }
    let all_positions: Vec<Id> = point_positions
        .iter()
        .flat_map(|p| p.iter().copied())
        .collect();
    let mut link_origin = Vec::new();
    let mut link_tip = Vec::new();
    let mut link_com = Vec::new();
    for (i, link) in layout.links.iter().enumerate() {
        link_origin.extend(mech.links[i].origin);
        link_com.extend(mech.links[i].com);
        let tip = match &link.tip {
            Some(t) => mech.point_position(i, t),
            None => mech.links[i].origin,
        };
        link_tip.extend(tip);
    }

    // ---- centre of mass and energy -----------------------------------------------------------------
    let com = mech.center_of_mass();
    let (q_syms, qd_syms2) = (mech.q.clone(), mech.qd.clone());
    let mut com_velocity = Vec::new();
    let mut com_jacobian = Vec::new();
    let mut com_jdot = Vec::new();
    for k in 0..2 {
        let row = mech.gradient_q(com[k]);
        com_velocity.push(mech.graph.time_derivative(com[k], &q_syms, &qd_syms2));
        com_jdot.push(mech.jdot_qd(&row));
        com_jacobian.extend(row);
    }
    let mut com_dvelocity_dq = Vec::new();
    for k in 0..2 {
        let row = mech.gradient_q(com_velocity[k]);
        com_dvelocity_dq.extend(row);
    }
    let (kinetic, potential) = mech.energies();

    // ---- functions -------------------------------------------------------------------------------
    let mut functions = vec![
        Function {
            name: "mass_matrix".into(),
            doc: "Mass matrix M(q) (kg, kg·m, kg·m² by coordinate pair), symmetric positive definite.".into(),
            uses_trig: true,
            inputs: vec![],
            outputs: vec![Output { name: "mass_matrix".into(), doc: "M(q)".into(), shape: Shape::Matrix(n, n), exprs: mass_matrix.clone() }],
        },
        Function {
            name: "bias".into(),
            doc: "Bias h(q, q̇) = C(q, q̇)·q̇ + g(q): Coriolis, centrifugal and gravity generalised forces (N, N·m), so that M·q̈ + h = τ.".into(),
            uses_trig: true,
            inputs: vec![qd_in()],
            outputs: vec![Output { name: "bias".into(), doc: "h(q, q̇)".into(), shape: Shape::Vector(n), exprs: bias.clone() }],
        },
        Function {
            name: "mass_matrix_and_bias".into(),
            doc: "M(q) and h(q, q̇) together, sharing subexpressions.".into(),
            uses_trig: true,
            inputs: vec![qd_in()],
            outputs: vec![
                Output { name: "mass_matrix".into(), doc: "M(q)".into(), shape: Shape::Matrix(n, n), exprs: mass_matrix.clone() },
                Output { name: "bias".into(), doc: "h(q, q̇)".into(), shape: Shape::Vector(n), exprs: bias.clone() },
            ],
        },
        Function {
            name: "inverse_dynamics".into(),
            doc: "Inverse dynamics τ = M(q)·a + h(q, q̇) (N, N·m) by the symbolic Newton–Euler recursion.".into(),
            uses_trig: true,
            inputs: vec![qd_in(), a_in()],
            outputs: vec![Output { name: "tau".into(), doc: "τ".into(), shape: Shape::Vector(n), exprs: inverse_dynamics.clone() }],
        },
        Function {
            name: "inverse_dynamics_derivatives".into(),
            doc: "Derivatives of the inverse dynamics for a given acceleration a: ∂(M(q)·a + h)/∂q and ∂h/∂q̇ (row i, column j: ∂τᵢ/∂qⱼ).".into(),
            uses_trig: true,
            inputs: vec![qd_in(), a_in()],
            outputs: vec![
                Output { name: "dtau_dq".into(), doc: "∂(M·a + h)/∂q".into(), shape: Shape::Matrix(n, n), exprs: dtau_dq },
                Output { name: "dtau_dqd".into(), doc: "∂h/∂q̇".into(), shape: Shape::Matrix(n, n), exprs: dtau_dqd },
            ],
        },
    ];
    if np > 0 {
        let names: Vec<String> = contact
            .iter()
            .map(|&i| layout.points[i].name.clone())
            .collect();
        functions.push(Function {
            name: "contact_points".into(),
            doc: format!(
                "Kinematics of the contact points {}: position p (m), velocity ṗ = J·q̇ (m/s), Jacobian J = ∂p/∂q and J̇·q̇ (m/s²). Row 2i + axis of `jacobian` belongs to point i (see [`CONTACT_POINTS`]), axis 0 = x, 1 = y.",
                names.join(", ")
            ),
            uses_trig: true,
            inputs: vec![q_in(), qd_in()],
            outputs: vec![
                Output { name: "position".into(), doc: "p, one row per point".into(), shape: Shape::Matrix(np, 2), exprs: cp_position },
                Output { name: "velocity".into(), doc: "ṗ, one row per point".into(), shape: Shape::Matrix(np, 2), exprs: cp_velocity },
                Output { name: "jacobian".into(), doc: "J, rows 2i (x) and 2i + 1 (y) for point i".into(), shape: Shape::Matrix(2 * np, n), exprs: cp_jacobian },
                Output { name: "jdot_qd".into(), doc: "J̇·q̇, one row per point".into(), shape: Shape::Matrix(np, 2), exprs: cp_jdot },
            ],
        });
        functions.push(Function {
            name: "contact_point_derivatives".into(),
            doc: "Derivatives for forces applied at the contact points: ∂ṗ/∂q (the velocity's dependence on configuration; its dependence on q̇ is J) and ∂(Jᵀ·f)/∂q for fixed forces f (N), f[2i + axis] at point i.".into(),
            uses_trig: true,
            inputs: vec![qd_in(), Input { name: "force".into(), len: 2 * np, doc: "forces on the contact points, f[2i + axis] (N)".into() }],
            outputs: vec![
                Output { name: "dvelocity_dq".into(), doc: "∂(J·q̇)/∂q, rows as in `contact_points`".into(), shape: Shape::Matrix(2 * np, n), exprs: cp_dvel_dq },
                Output { name: "djtf_dq".into(), doc: "∂(Jᵀ·f)/∂q".into(), shape: Shape::Matrix(n, n), exprs: d_jt_force_dq },
            ],
        });
    }
    let npts = layout.points.len();
    if npts > 0 {
        functions.push(Function {
            name: "points".into(),
            doc: "World positions of every named point (m), in the order of [`POINTS`].".into(),
            uses_trig: true,
            inputs: vec![q_in()],
            outputs: vec![Output {
                name: "position".into(),
                doc: "one row per point".into(),
                shape: Shape::Matrix(npts, 2),
                exprs: all_positions,
            }],
        });
    }
    let nl = layout.links.len();
    functions.push(Function {
        name: "link_frames".into(),
        doc: "World positions (m) of each link's joint origin, drawing tip and centre of mass, in the order of [`LINKS`].".into(),
        uses_trig: true,
        inputs: vec![q_in()],
        outputs: vec![
            Output { name: "origin".into(), doc: "joint origin".into(), shape: Shape::Matrix(nl, 2), exprs: link_origin },
            Output { name: "tip".into(), doc: "drawing tip (the origin when the layout gives none)".into(), shape: Shape::Matrix(nl, 2), exprs: link_tip },
            Output { name: "com".into(), doc: "centre of mass".into(), shape: Shape::Matrix(nl, 2), exprs: link_com },
        ],
    });
    functions.push(Function {
        name: "center_of_mass".into(),
        doc: "Whole-body centre of mass c = Σ m_b c_b / Σ m_b (m), its velocity (m/s), Jacobian ∂c/∂q, J̇·q̇ (m/s²) and ∂ċ/∂q.".into(),
        uses_trig: true,
        inputs: vec![q_in(), qd_in()],
        outputs: vec![
            Output { name: "position".into(), doc: "c".into(), shape: Shape::Vector(2), exprs: com.to_vec() },
            Output { name: "velocity".into(), doc: "ċ".into(), shape: Shape::Vector(2), exprs: com_velocity },
            Output { name: "jacobian".into(), doc: "∂c/∂q".into(), shape: Shape::Matrix(2, n), exprs: com_jacobian },
            Output { name: "jdot_qd".into(), doc: "J̇·q̇".into(), shape: Shape::Vector(2), exprs: com_jdot },
            Output { name: "dvelocity_dq".into(), doc: "∂ċ/∂q (the velocity's dependence on configuration; on q̇ it is the Jacobian)".into(), shape: Shape::Matrix(2, n), exprs: com_dvelocity_dq },
        ],
    });
    functions.push(Function {
        name: "energy".into(),
        doc: "Kinetic energy T = Σ ½ m_b |ċ_b|² + ½ I_b ω_b² and potential energy V = Σ m_b g y_b (J).".into(),
        uses_trig: true,
        inputs: vec![q_in(), qd_in()],
        outputs: vec![
            Output { name: "kinetic".into(), doc: "T".into(), shape: Shape::Scalar, exprs: vec![kinetic] },
            Output { name: "potential".into(), doc: "V".into(), shape: Shape::Scalar, exprs: vec![potential] },
        ],
    });

    // ---- topologies ---------------------------------------------------------------------------
    let a_syms = mech.a.clone();
    for topology in &layout.topologies {
        let components = layout.constraint_components(topology);
        let nc = components.len();
        let zero = mech.graph.zero();
        let mut value = vec![zero; max_constraints];
        let mut jac = vec![zero; max_constraints * n];
        let mut jdot = vec![zero; max_constraints];
        let mut d_ja_dq = vec![zero; max_constraints * n];
        let mut d_jdot_dq = vec![zero; max_constraints * n];
        let mut d_jdot_dqd = vec![zero; max_constraints * n];
        let mut jt_lambda = vec![zero; n];
        for (r, c) in components.iter().enumerate() {
            let e = point_positions[c.point][c.axis];
            let row = mech.gradient_q(e);
            value[r] = e;
            jdot[r] = mech.jdot_qd(&row);
            let ja = mech.dot(&row, &a_syms);
            let d = mech.gradient_q(ja);
            d_ja_dq[r * n..(r + 1) * n].copy_from_slice(&d);
            let d = mech.gradient_q(jdot[r]);
            d_jdot_dq[r * n..(r + 1) * n].copy_from_slice(&d);
            let d = mech.gradient_qd(jdot[r]);
            d_jdot_dqd[r * n..(r + 1) * n].copy_from_slice(&d);
            for i in 0..n {
                let t = mech.graph.mul(row[i], lambda[r]);
                jt_lambda[i] = mech.graph.add(jt_lambda[i], t);
            }
            jac[r * n..(r + 1) * n].copy_from_slice(&row);
        }
        let mut d_jt_lambda_dq = Vec::with_capacity(n * n);
        for i in 0..n {
            d_jt_lambda_dq.extend(mech.gradient_q(jt_lambda[i]));
        }
        let nm = &topology.name;
        let rows_doc = format!(
            "rows 0..{nc} ({}); rows {nc}..{max_constraints} are zero",
            topology.constraints.join(", ")
        );
        functions.push(Function {
            name: format!("{nm}_constraints"),
            doc: format!("Constraints of topology `{nm}` ({}): the constrained point coordinates φ(q) (m), their Jacobian J = ∂φ/∂q and J̇·q̇ (m/s²); {rows_doc}.", topology.description),
            uses_trig: true,
            inputs: vec![q_in(), qd_in()],
            outputs: vec![
                Output { name: "position".into(), doc: "φ(q)".into(), shape: Shape::Vector(max_constraints), exprs: value },
                Output { name: "jacobian".into(), doc: "J".into(), shape: Shape::Matrix(max_constraints, n), exprs: jac },
                Output { name: "jdot_qd".into(), doc: "J̇·q̇".into(), shape: Shape::Vector(max_constraints), exprs: jdot },
            ],
        });
        functions.push(Function {
            name: format!("{nm}_constraint_derivatives"),
            doc: format!("Derivatives of the constraints of topology `{nm}` for a given acceleration a and constraint force λ: ∂(J·a)/∂q, ∂(J̇·q̇)/∂q, ∂(J̇·q̇)/∂q̇ and ∂(Jᵀ·λ)/∂q; {rows_doc}."),
            uses_trig: true,
            inputs: vec![qd_in(), a_in(), Input { name: "lambda".into(), len: max_constraints, doc: "constraint forces λ (N), one per constraint row".into() }],
            outputs: vec![
                Output { name: "dja_dq".into(), doc: "∂(J·a)/∂q".into(), shape: Shape::Matrix(max_constraints, n), exprs: d_ja_dq },
                Output { name: "djdotqd_dq".into(), doc: "∂(J̇·q̇)/∂q".into(), shape: Shape::Matrix(max_constraints, n), exprs: d_jdot_dq },
                Output { name: "djdotqd_dqd".into(), doc: "∂(J̇·q̇)/∂q̇".into(), shape: Shape::Matrix(max_constraints, n), exprs: d_jdot_dqd },
                Output { name: "djtlambda_dq".into(), doc: "∂(Jᵀ·λ)/∂q".into(), shape: Shape::Matrix(n, n), exprs: d_jt_lambda_dq },
            ],
        });
    }

    // ---- emission --------------------------------------------------------------------------------
    let mut pool = ConstantPool::new();
    for f in &mut functions {
        for o in &mut f.outputs {
            for e in &mut o.exprs {
                *e = pool.rewrite(&mut mech.graph, *e);
            }
        }
    }
    let graph = &mech.graph;
    let mut emitter = ModuleEmitter::new(graph, pool.definitions());
    emitter.register(&functions);
    let mut op_counts = Vec::new();
    let mut function_tokens = Vec::new();
    for f in &functions {
        let (tokens, ops) = emitter.function(f);
        op_counts.push((f.name.clone(), ops));
        function_tokens.push(tokens);
    }
    let (constants_body, constants_ops) = emitter.constants_body();
    op_counts.insert(0, ("Model::new".to_string(), constants_ops));
    let nk = emitter.constant_count();
    let trig_fields = emitter.trig_fields().to_vec();
    let trig_body = emitter.trig_body();
    let sin_cos_kernel = sin_cos_kernel();

    let parameters = &layout.parameters;
    let param_idents: Vec<_> = parameters
        .iter()
        .map(|p| format_ident!("{}", p.name))
        .collect();
    let param_names: Vec<&str> = parameters.iter().map(|p| p.name.as_str()).collect();
    let param_units: Vec<&str> = parameters.iter().map(|p| p.unit.as_str()).collect();
    let param_docs: Vec<String> = parameters
        .iter()
        .map(|p| format!(" {} ({}).", p.description, p.unit))
        .collect();
    let np_params = lit(parameters.len());
    let coordinates = &mech.coordinates;
    let nlit = lit(n);
    let link_names: Vec<&str> = layout.links.iter().map(|l| l.name.as_str()).collect();
    let point_names: Vec<&str> = layout.points.iter().map(|p| p.name.as_str()).collect();
    let contact_names: Vec<&str> = contact
        .iter()
        .map(|&i| layout.points[i].name.as_str())
        .collect();
    let nl_lit = lit(nl);
    let npts_lit = lit(npts);
    let np_lit = lit(np);
    let nk_lit = lit(nk.max(1));
    let coordinate_consts: Vec<TokenStream> = coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let name = format_ident!("{}", c.to_uppercase());
            let i = lit(i);
            let doc = format!(" Index of coordinate `{c}` in q.");
            quote!(#[doc = #doc] pub const #name: usize = #i;)
        })
        .collect();
    let point_consts: Vec<TokenStream> = contact
        .iter()
        .enumerate()
        .map(|(r, &i)| {
            let name = format_ident!("{}", layout.points[i].name.to_uppercase());
            let r = lit(r);
            let doc = format!(
                " Index of contact point `{}` in [`CONTACT_POINTS`].",
                layout.points[i].name
            );
            quote!(#[doc = #doc] pub const #name: usize = #r;)
        })
        .collect();
    // Parent coordinate of each coordinate in the expanded tree (Featherstone's λ).
    let mut coordinate_parent: Vec<Option<usize>> = vec![None; n];
    for (b, link) in layout.links.iter().enumerate() {
        match &link.joint {
            Joint::Planar { .. } => {
                coordinate_parent[1] = Some(0);
                coordinate_parent[2] = Some(1);
            }
            Joint::Revolute { .. } => {
                let p = mech.links[b].parent.expect("revolute has parent");
                coordinate_parent[mech.links[b].coordinate] = Some(mech.links[p].coordinate);
            }
        }
    }
    let parent_tokens: Vec<TokenStream> = coordinate_parent
        .iter()
        .map(|p| match p {
            Some(i) => {
                let i = lit(*i);
                quote!(Some(#i))
            }
            None => quote!(None),
        })
        .collect();
    let (ltdl_factor, ltdl_solve, ltdl_solve_columns) = ltdl(&coordinate_parent);

    let trig_idents: Vec<_> = trig_fields
        .iter()
        .flat_map(|(_, s, c)| [format_ident!("{}", s), format_ident!("{}", c)])
        .collect();
    let trig_docs: Vec<String> = trig_fields
        .iter()
        .flat_map(|(_, s, c)| {
            [
                format!(" `{s}`: sine of an absolute segment angle."),
                format!(" `{c}`: cosine of an absolute segment angle."),
            ]
        })
        .collect();
    let trig_count = trig_fields.len();

    // Topology enum and dispatch.
    let variants: Vec<_> = layout
        .topologies
        .iter()
        .map(|t| format_ident!("{}", camel(&t.name)))
        .collect();
    let variant_docs: Vec<String> = layout
        .topologies
        .iter()
        .map(|t| {
            format!(
                " `{}`: {} ({}).",
                t.name,
                t.description,
                t.constraints.join(", ")
            )
        })
        .collect();
    let topology_names: Vec<&str> = layout.topologies.iter().map(|t| t.name.as_str()).collect();
    let topology_counts: Vec<Literal> = layout
        .topologies
        .iter()
        .map(|t| lit(t.constraints.len()))
        .collect();
    let constraint_fns: Vec<_> = layout
        .topologies
        .iter()
        .map(|t| format_ident!("{}_constraints", t.name))
        .collect();
    let derivative_fns: Vec<_> = layout
        .topologies
        .iter()
        .map(|t| format_ident!("{}_constraint_derivatives", t.name))
        .collect();
    let topology_components: Vec<TokenStream> = layout
        .topologies
        .iter()
        .map(|t| {
            let comps: Vec<TokenStream> = layout
                .constraint_components(t)
                .iter()
                .map(|c| {
                    let p = lit(c.point);
                    let a = lit(c.axis);
                    quote!((#p, #a))
                })
                .collect();
            quote!(&[#(#comps),*])
        })
        .collect();
    let nt = lit(layout.topologies.len());
    let mc = lit(max_constraints.max(1));
    let topology_section = if layout.topologies.is_empty() {
        quote!()
    } else {
        quote! {
            /// Largest number of constraints of any topology; constraint buffers have this many rows.
            pub const MAX_CONSTRAINTS: usize = #mc;

            /// The contact topologies of the layout: named sets of holonomic point constraints.
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
            pub enum Topology {
                #( #[doc = #variant_docs] #variants, )*
            }

            impl Topology {
                /// Every topology, in layout order.
                pub const ALL: [Topology; #nt] = [#(Topology::#variants),*];

                /// The layout's name of the topology.
                pub fn name(self) -> &'static str {
                    match self { #(Topology::#variants => #topology_names,)* }
                }

                /// Number of scalar constraints.
                pub fn constraint_count(self) -> usize {
                    match self { #(Topology::#variants => #topology_counts,)* }
                }

                /// The constrained components: (index into [`POINTS`], axis 0 = x or 1 = y).
                pub fn components(self) -> &'static [(usize, usize)] {
                    match self { #(Topology::#variants => #topology_components,)* }
                }

                /// The topology named `name`.
                pub fn from_name(name: &str) -> Option<Topology> {
                    Topology::ALL.into_iter().find(|t| t.name() == name)
                }
            }

            /// The constraints of `topology` (see the topology's own function); returns the
            /// number of rows used.
            #[allow(clippy::too_many_arguments)]
            pub fn constraints(
                topology: Topology,
                model: &Model,
                trig: &Trig,
                q: &[f64; NQ],
                qd: &[f64; NQ],
                position: &mut [f64; MAX_CONSTRAINTS],
                jacobian: &mut [[f64; NQ]; MAX_CONSTRAINTS],
                jdot_qd: &mut [f64; MAX_CONSTRAINTS],
            ) -> usize {
                match topology {
                    #(Topology::#variants => #constraint_fns(model, trig, q, qd, position, jacobian, jdot_qd),)*
                }
                topology.constraint_count()
            }

            /// The constraint derivatives of `topology` (see the topology's own function).
            #[allow(clippy::too_many_arguments)]
            pub fn constraint_derivatives(
                topology: Topology,
                model: &Model,
                trig: &Trig,
                qd: &[f64; NQ],
                a: &[f64; NQ],
                lambda: &[f64; MAX_CONSTRAINTS],
                dja_dq: &mut [[f64; NQ]; MAX_CONSTRAINTS],
                djdotqd_dq: &mut [[f64; NQ]; MAX_CONSTRAINTS],
                djdotqd_dqd: &mut [[f64; NQ]; MAX_CONSTRAINTS],
                djtlambda_dq: &mut [[f64; NQ]; NQ],
            ) {
                match topology {
                    #(Topology::#variants => #derivative_fns(model, trig, qd, a, lambda, dja_dq, djdotqd_dq, djdotqd_dqd, djtlambda_dq),)*
                }
            }
        }
    };

    let module_doc_inner: Vec<TokenStream> = layout
        .description
        .lines()
        .chain(std::iter::once(""))
        .map(str::to_string)
        .chain(std::iter::once(format!(
            "Generated from the link layout `{}`: {} coordinates ({}), {} links, {} named points, {} topologies. Every function takes the run-time [`Model`] (the subject's [`Params`] plus {} per-subject constants hoisted out of the equations) and a [`Trig`] ({} sine–cosine pairs of absolute segment angles, computed once per configuration). Nothing allocates.",
            layout.name, n, coordinates.join(", "), nl, npts, layout.topologies.len(), nk, trig_count
        )))
        .map(|l| {
            let l = format!(" {l}");
            quote!(#![doc = #l])
        })
        .collect();

    let tokens = quote! {
        #(#module_doc_inner)*

        /// Number of generalised coordinates.
        pub const NQ: usize = #nlit;
        /// Coordinate names, in the order of q.
        pub const COORDINATES: [&str; NQ] = [#(#coordinates),*];
        #(#coordinate_consts)*
        /// Parent coordinate of each coordinate in the expanded kinematic tree (the sparsity of
        /// M and of its LᵀDL factor).
        pub const COORDINATE_PARENTS: [Option<usize>; NQ] = [#(#parent_tokens),*];
        /// Link names, in layout order.
        pub const LINKS: [&str; #nl_lit] = [#(#link_names),*];
        /// Named points, in layout order.
        pub const POINTS: [&str; #npts_lit] = [#(#point_names),*];
        /// Contact points (a subset of [`POINTS`]), in the order of [`contact_points`].
        pub const CONTACT_POINTS: [&str; #np_lit] = [#(#contact_names),*];
        #(#point_consts)*

        /// The run-time parameters of the layout (SI units), e.g. from a subject's
        /// anthropometry. A new subject never needs regeneration.
        #[derive(Clone, Debug, PartialEq)]
        pub struct Params {
            #( #[doc = #param_docs] pub #param_idents: f64, )*
        }

        impl Params {
            /// Parameter names, in declaration order.
            pub const NAMES: [&str; #np_params] = [#(#param_names),*];
            /// Parameter units, in declaration order.
            pub const UNITS: [&str; #np_params] = [#(#param_units),*];

            /// Builds the parameters by name; `Err(name)` names the first one missing.
            pub fn from_fn(mut value: impl FnMut(&str) -> Option<f64>) -> Result<Params, &'static str> {
                Ok(Params { #( #param_idents: value(#param_names).ok_or(#param_names)?, )* })
            }

            /// The parameter named `name`.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    #( #param_names => Some(self.#param_idents), )*
                    _ => None,
                }
            }

            /// All values, in declaration order.
            pub fn to_array(&self) -> [f64; #np_params] {
                [#(self.#param_idents),*]
            }
        }

        /// A subject's model: its parameters and the per-subject constants derived from them.
        #[derive(Clone, Debug)]
        pub struct Model {
            /// The parameters.
            pub params: Params,
            constants: [f64; #nk_lit],
        }

        impl Model {
            /// Precomputes the parameter-only subexpressions of every function.
            pub fn new(params: Params) -> Model {
                let mut constants = [0.0; #nk_lit];
                {
                    let p = &params;
                    let _ = p;
                    #constants_body
                }
                Model { params, constants }
            }
        }

        /// Sines and cosines of the absolute segment angles at one configuration.
        #[derive(Clone, Copy, Debug)]
        pub struct Trig {
            #( #[doc = #trig_docs] pub #trig_idents: f64, )*
        }

        impl Trig {
            /// The sines and cosines of every absolute segment angle, by [`sin_cos`].
            #[inline]
            pub fn new(q: &[f64; NQ]) -> Trig {
                #trig_body
                Trig { #(#trig_idents),* }
            }
        }

        #sin_cos_kernel

        /// The LᵀDL factorisation M = LᵀDL of the mass matrix, sparse along the kinematic tree
        /// (Featherstone 2008, §6.5): `l[i][j]` for j an ancestor of i holds L, and `d_inv[i]`
        /// holds 1/Dᵢᵢ. No fill-in arises; other entries are unspecified.
        #[derive(Clone, Copy, Debug)]
        pub struct Ltdl {
            /// Unit lower-triangular factor L (ancestor entries only).
            pub l: [[f64; NQ]; NQ],
            /// Reciprocals of the diagonal factor D.
            pub d_inv: [f64; NQ],
        }

        #ltdl_factor
        #ltdl_solve
        #ltdl_solve_columns

        #(#function_tokens)*

        #topology_section
    };
    let source = format_file(tokens)?;
    Ok(GeneratedModule {
        source,
        op_counts,
        constant_count: nk,
        trig_count,
    })
}

/// Emits `sin_cos`, a branch-free sine and cosine that the compiler can vectorise across the
/// angles of [`Trig::new`]: Cody–Waite reduction by π/2 in three parts, then Taylor polynomials
/// of degree 15 (sine) and 16 (cosine) on [−π/4, π/4], whose truncation error is below
/// 7·10⁻¹⁷; the quadrant selects and signs the results. Arguments beyond 2¹⁹·π/2 fall back to
/// `libm` (the same bits on every CPU).
fn sin_cos_kernel() -> TokenStream {
    // π/2 as a double-double (hi + lo), split so that k·P1 and k·P2 are exact for |k| < 2¹⁹.
    let hi = std::f64::consts::FRAC_PI_2;
    let lo = 6.123_233_995_736_766e-17;
    let p1 = f64::from_bits(hi.to_bits() & !((1u64 << 21) - 1));
    let p2 = hi - p1;
    let p3 = lo;
    let factorial = |n: u32| (1..=n).map(f64::from).product::<f64>();
    let sin_coefficients: Vec<TokenStream> = (1..=7)
        .rev()
        .map(|i| crate::emit::float_literal((-1f64).powi(i) / factorial(2 * i as u32 + 1)))
        .collect();
    let cos_coefficients: Vec<TokenStream> = (2..=8)
        .rev()
        .map(|i| crate::emit::float_literal((-1f64).powi(i) / factorial(2 * i as u32)))
        .collect();
    let (p1, p2, p3) = (
        crate::emit::float_literal(p1),
        crate::emit::float_literal(p2),
        crate::emit::float_literal(p3),
    );
    // Estrin's scheme in z = r² (Knuth, TAOCP vol. 2, §4.6.4): pairs (c₀ + c₁z), (c₂ + c₃z), …
    // combined with z² and z⁴, so the dependency chain is about half as deep as Horner's
    // rule; the kernel is latency-bound, not throughput-bound.
    let estrin = |ascending: &[TokenStream]| {
        let mut pairs: Vec<TokenStream> = ascending
            .chunks(2)
            .map(|c| match c {
                [a, b] => quote!((#a + #b * r2)),
                [a] => quote!(#a),
                _ => unreachable!(),
            })
            .collect();
        let mut power = quote!(r4);
        let mut level = 0;
        while pairs.len() > 1 {
            pairs = pairs
                .chunks(2)
                .map(|c| match c {
                    [a, b] => quote!((#a + #power * #b)),
                    [a] => a.clone(),
                    _ => unreachable!(),
                })
                .collect();
            level += 1;
            power = if level == 1 {
                quote!(r8)
            } else {
                quote!((r8 * r8))
            };
        }
        pairs.pop().expect("at least one coefficient")
    };
    let horner = |descending: &[TokenStream]| {
        let ascending: Vec<TokenStream> = descending.iter().rev().cloned().collect();
        estrin(&ascending)
    };
    let sine_polynomial = horner(&sin_coefficients);
    let cosine_polynomial = horner(&cos_coefficients);
    quote! {
        /// Largest |x| the branch-free path of [`sin_cos_many`] reduces exactly (2¹⁹·π/2).
        const SIN_COS_LIMIT: f64 = 823_549.0;

        /// Sines and cosines of `N` angles (rad), each to within about one unit in the last
        /// place, written so that the compiler vectorises the loop.
        ///
        /// Cody–Waite reduction r = x − k·π/2 with π/2 split in three parts; Taylor
        /// polynomials in r of degree 15 (sine) and 16 (cosine); the quadrant k mod 4, read
        /// from the low bits of the rounded value, swaps and signs the results by bit
        /// operations. Arguments beyond [`SIN_COS_LIMIT`] (or not finite) use `libm`
        /// (the same bits on every CPU) for the whole batch.
        ///
        /// On x86-64 processors with AVX2 the same code runs compiled for 256-bit vectors
        /// (selected at run time); no fused multiply-add is used on any path, so every path
        /// gives the same bits.
        #[inline]
        pub fn sin_cos_many<const N: usize>(x: &[f64; N], sines: &mut [f64; N], cosines: &mut [f64; N]) {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the processor supports AVX2, checked just above.
                    unsafe { sin_cos_many_avx2(x, sines, cosines) };
                    return;
                }
            }
            sin_cos_many_portable(x, sines, cosines);
        }

        /// [`sin_cos_many_portable`] compiled for AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn sin_cos_many_avx2<const N: usize>(x: &[f64; N], sines: &mut [f64; N], cosines: &mut [f64; N]) {
            sin_cos_many_portable(x, sines, cosines);
        }

        /// The reduction and polynomials of [`sin_cos_many`], for any instruction set.
        #[inline(always)]
        fn sin_cos_many_portable<const N: usize>(x: &[f64; N], sines: &mut [f64; N], cosines: &mut [f64; N]) {
            const ROUND: f64 = 6_755_399_441_055_744.0;
            if !x.iter().all(|v| v.abs() <= SIN_COS_LIMIT) {
                for i in 0..N {
                    (sines[i], cosines[i]) = libm::sincos(x[i]);
                }
                return;
            }
            for i in 0..N {
                let rounded = x[i] * core::f64::consts::FRAC_2_PI + ROUND;
                let k = rounded - ROUND;
                let quadrant = rounded.to_bits();
                let r = ((x[i] - k * #p1) - k * #p2) - k * #p3;
                let r2 = r * r;
                let r4 = r2 * r2;
                let r8 = r4 * r4;
                let sine = r + r * r2 * (#sine_polynomial);
                let cosine = 1.0 - 0.5 * r2 + r4 * (#cosine_polynomial);
                let swap = (quadrant & 1).wrapping_neg();
                let s = (cosine.to_bits() & swap) | (sine.to_bits() & !swap);
                let c = (sine.to_bits() & swap) | (cosine.to_bits() & !swap);
                sines[i] = f64::from_bits(s ^ ((quadrant & 2) << 62));
                cosines[i] = f64::from_bits(c ^ (((quadrant + 1) & 2) << 62));
            }
        }

        /// Sine and cosine of one angle (rad), by [`sin_cos_many`].
        #[inline]
        pub fn sin_cos(x: f64) -> (f64, f64) {
            let (mut s, mut c) = ([0.0], [0.0]);
            sin_cos_many(&[x], &mut s, &mut c);
            (s[0], c[0])
        }
    }
}

/// Emits the sparse LᵀDL factorisation and solves for the tree with parents `parent`.
fn ltdl(parent: &[Option<usize>]) -> (TokenStream, TokenStream, TokenStream) {
    let n = parent.len();
    let ancestors = |i: usize| {
        let mut out = Vec::new();
        let mut j = parent[i];
        while let Some(p) = j {
            out.push(p);
            j = parent[p];
        }
        out
    };
    let mut factor = Vec::new();
    for k in (0..n).rev() {
        let kl = lit(k);
        for i in ancestors(k) {
            let il = lit(i);
            let mut updates = Vec::new();
            let mut chain = vec![i];
            chain.extend(ancestors(i));
            for j in chain {
                let jl = lit(j);
                updates.push(quote!(h[#il][#jl] -= ratio * h[#kl][#jl];));
            }
            factor.push(quote! {
                {
                    let ratio = h[#kl][#il] / h[#kl][#kl];
                    #(#updates)*
                    h[#kl][#il] = ratio;
                }
            });
        }
    }
    let d_inv: Vec<TokenStream> = (0..n)
        .map(|i| {
            let il = lit(i);
            quote!(1.0 / h[#il][#il])
        })
        .collect();
    let factor = quote! {
        /// Factorises M = LᵀDL along the kinematic tree (Featherstone 2008, Table 6.3).
        #[inline]
        pub fn ltdl_factor(mass_matrix: &[[f64; NQ]; NQ]) -> Ltdl {
            let mut h = *mass_matrix;
            #(#factor)*
            Ltdl { d_inv: [#(#d_inv),*], l: h }
        }
    };
    let mut back = Vec::new();
    let mut back_cols = Vec::new();
    for i in (0..n).rev() {
        let il = lit(i);
        for j in ancestors(i) {
            let jl = lit(j);
            back.push(quote!(x[#jl] -= f.l[#il][#jl] * x[#il];));
            back_cols.push(quote! {
                let l = f.l[#il][#jl];
                for c in 0..K { x[#jl][c] -= l * x[#il][c]; }
            });
        }
    }
    let mut diag = Vec::new();
    let mut diag_cols = Vec::new();
    for i in 0..n {
        let il = lit(i);
        diag.push(quote!(x[#il] *= f.d_inv[#il];));
        diag_cols.push(quote! {
            let d = f.d_inv[#il];
            for c in 0..K { x[#il][c] *= d; }
        });
    }
    let mut forward = Vec::new();
    let mut forward_cols = Vec::new();
    for i in 0..n {
        let il = lit(i);
        for j in ancestors(i) {
            let jl = lit(j);
            forward.push(quote!(x[#il] -= f.l[#il][#jl] * x[#jl];));
            forward_cols.push(quote! {
                let l = f.l[#il][#jl];
                for c in 0..K { x[#il][c] -= l * x[#jl][c]; }
            });
        }
    }
    let solve = quote! {
        /// Solves M·x = b in place (x holds b on entry) with the factorisation of [`ltdl_factor`].
        #[inline]
        pub fn ltdl_solve(f: &Ltdl, x: &mut [f64; NQ]) {
            #(#back)*
            #(#diag)*
            #(#forward)*
        }
    };
    let solve_columns = quote! {
        /// Solves M·X = B for K right-hand sides at once (X holds B on entry, one row per
        /// coordinate), with the factorisation of [`ltdl_factor`].
        #[inline]
        pub fn ltdl_solve_columns<const K: usize>(f: &Ltdl, x: &mut [[f64; K]; NQ]) {
            #(#back_cols)*
            #(#diag_cols)*
            #(#forward_cols)*
        }
    };
    (factor, solve, solve_columns)
}
