//! # coilc — iterative learning control for constrained robot arms
//!
//! ## Brief overview
//!
//! - [`Model`] — an immutable description of a serial arm (DH, modified-DH
//!   or general URDF-style joints, link inertias, armature, friction,
//!   limits), built by [`ModelBuilder`], loaded from a URDF file by
//!   [`urdf::load_file`], or taken from [`models`] (the two published
//!   PUMA 560 parameter sets).
//! - [`Data`] — the preallocated workspace an algorithm writes into; one per
//!   thread, built once with [`Data::new`].
//! - Algorithms, all in place and allocation-free: [`rnea`] (inverse
//!   dynamics), [`crba`] (mass matrix), [`aba`] (forward dynamics),
//!   [`gravity`], [`coriolis`], [`forward_kinematics`].
//! - [`ilc`] — the learning side: stop rules, the update law, trial records,
//!   admissibility checks and convergence diagnostics. It never calls the
//!   simulator, so a real robot's loop can use it.
//! - [`sim`] — the closed-loop trial simulator (computed-torque feedback on
//!   an estimated model, RK4, exact stop times) and the experiment runner.
//!
//! ## Example
//!
//! ```
//! use coilc::{models, Data};
//!
//! let robot = models::puma560();
//! let mut data = Data::new(&robot);
//! let q = [0.0, 0.5, -1.0, 0.0, 0.3, 0.0];
//! // Torque that holds the arm still at q (N·m): g(q).
//! let g = coilc::gravity(&robot, &mut data, &q).unwrap();
//! assert!(g[1] > 10.0);
//! // Forward dynamics with exactly that torque gives zero acceleration.
//! let tau = g.to_vec();
//! let qdd = coilc::aba(&robot, &mut data, &q, &[0.0; 6], &tau).unwrap();
//! assert!(qdd.iter().all(|a| a.abs() < 1e-9));
//! ```

// No unsafe code in the library (the workspace lint is only `deny`, so that
// a test binary can install a counting allocator).
#![forbid(unsafe_code)]

pub mod arm;
pub mod error;
pub mod experiment;
pub mod ilc;
pub mod mjcf;
pub mod signal;

pub use error::{Error, Result};
pub use signal::{Reference, Signal, TimeGrid};
pub mod models;
pub mod persist;
pub mod robot;

mod convenience;
mod data;
mod dynamics;
mod model;

pub use data::Data;
pub use dynamics::{
    aba, coriolis, crba, forward_kinematics, gravity, joint_friction, nonlinear_effects, rnea,
};
pub use model::{
    Consistency, CoulombLaw, DhConvention, DhRow, Frame, JointLimits, JointOrigin, JointType,
    LinkSpec, Model, ModelBuilder, ModelWarning, Motor,
};
pub mod paper;
pub mod sim;
pub mod trajectory;
pub mod urdf;

/// The README's code blocks, compiled and run as doc tests.
#[doc = include_str!("../../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
