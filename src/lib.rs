//! # gaitmpc
//!
//! Predictive simulation of human walking from body measurements: a planar 7-link, 9-DOF model
//! whose equations of motion are generated symbolically (crate `generated`, produced by crate
//! `codegen`), walked through a full gait cycle by a model predictive controller.
//!
//! Equations of motion, in the generalised coordinates
//! `q = [x, y, θ_hat, hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l]`:
//!
//! $$ M(q)\,\ddot q + h(q, \dot q) = \tau + J_c(q)^\top \lambda $$
//!
//! with `M` the mass matrix (kg, kg·m, kg·m²), `h` the bias (Coriolis, centrifugal, gravity),
//! `τ` the joint torques (N·m; zero on the three root coordinates), `J_c` the Jacobian of the
//! contact points and `λ` the contact forces (N).
//!
//! Module dependencies run one way: `model` → {`plant`, `internal`} → `mpc` → `cycle` →
//! `evaluation` → `run` → `study` (and the `gait` binary's CLI over them; ARCHITECTURE.md
//! has the full map). The `solver` module knows nothing about gait.
#![allow(confusable_idents, mixed_script_confusables)]
#![allow(clippy::needless_range_loop)] // index loops read like the equations in numerical code

pub mod actuation;
pub mod basis;
pub mod contact;
pub mod cycle;
pub mod evaluation;
pub mod export;
pub mod internal;
pub mod model;
pub mod mpc;
pub mod plant;
pub mod plots;
pub mod report;
pub mod run;
pub mod solver;
pub mod study;
pub mod subject;
