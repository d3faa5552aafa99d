//! The sous core.
//!
//! sous runs behavior trees of robot skills on a simulated or real backend. This crate is everything
//! between a tree file and the robot:
//!
//! - [`tree`]: sous's RON tree format (composites, decorators, `Until`, subtrees with parameters,
//!   `$param` references, `requires`), loaded with every problem reported at once, located as
//!   `file:line:col`, with "did you mean" hints;
//! - [`registry`]: one table of node kinds, built in or loaded from plugins, each with its documented
//!   parameter schema and origin;
//! - [`plugin`]: the loader of plugin libraries over sous's versioned C ABI;
//! - [`build`] and [`engine`]: every node is built before the first tick, then ticked by sous's own
//!   engine, which calls `start()` on a leaf's first tick and `halt()` on a pre-empted one in the
//!   same cycle;
//! - [`executor`]: the fixed-rate cycle (observe, monitors, tick, safety envelope, command, record) on
//!   the backend's clock;
//! - [`safety`], [`recorder`] (MCAP), [`summary`] (the run summary), [`scripted`] (a scripted
//!   backend for tests), [`dot`] (Graphviz), [`bonsai`] (the same tree as a `bonsai_bt::Behavior`).
//!
//! # Why sous ticks its own engine
//!
//! bonsai-bt cannot halt a running action, tell a first tick from a later one, or name a node. The
//! framework must halt a pre-empted skill *in the cycle it is pre-empted*, or a knife keeps moving for
//! a cycle it should not; doing that on top of bonsai-bt means knowing which subtrees bonsai-bt just
//! abandoned, which its API does not expose. So the framework ticks its own flattened engine with
//! BehaviorTree.CPP's semantics, and keeps bonsai-bt as the reference for the semantics both share:
//! every tree compiles to a `bonsai_bt::Behavior` ([`bonsai::to_behavior`]), and a test ticks both on
//! the same trees and compares.

pub mod bench;
pub mod bonsai;
pub mod build;
pub mod builtin;
pub mod diag;
pub mod dot;
pub mod engine;
pub mod executor;
pub mod plugin;
pub mod recorder;
pub mod registry;
pub mod ron_ast;
pub mod safety;
pub mod scripted;
pub mod summary;
pub mod tree;

pub use diag::{Diagnostic, Diagnostics};
pub use registry::{Origin, Registry};
pub use tree::load::{LoadOptions, LoadedTree, load_tree};
