//! The sous core.
//!
//! sous runs behavior trees of robot skills on a simulated or real backend. This crate is everything
//! between a tree file and the robot:
//!
//! - [`tree`]: sous's RON tree format (composites, decorators, `Until`, subtrees with parameters,
//!   `$param` references, `requires`), loaded with every problem reported at once, located as
//!   `file:line:col`, with "did you mean" hints;
//! - [`registry`]: one table of node kinds and backends, built in or loaded from plugins, each with
//!   its documented parameter schema and origin; a package registers all of its entries or none;
//! - [`plugin`]: the loader of plugin libraries over sous's versioned C ABI, and the host side of
//!   that boundary (blackboard values, events, sensor frames, commands);
//! - [`setup`]: which registered backend a setup file is for; a robot is described from its setup
//!   file without connecting to it;
//! - [`build`] and [`engine`]: every sensor, leaf and monitor is built before the first tick (and a
//!   key some node reads but nothing writes is a located error), then ticked by sous's own
//!   engine, which calls `start()` on a leaf's first tick and `halt()` on a pre-empted one in the
//!   same cycle;
//! - [`executor`]: the fixed-rate cycle (observe, monitors, tick, safety envelope, command, record) on
//!   the backend's clock;
//! - [`safety`], [`recorder`] (MCAP), [`summary`] (the run summary), [`scripted`] (a scripted
//!   backend for tests), [`dot`] (Graphviz).
//!
//! # Why sous ticks its own engine
//!
//! bonsai-bt cannot halt a running action, tell a first tick from a later one, or name a node. The
//! framework must halt a pre-empted skill *in the cycle it is pre-empted*, or a knife keeps moving for
//! a cycle it should not; doing that on top of bonsai-bt means knowing which subtrees bonsai-bt just
//! abandoned, which its API does not expose. So the framework ticks its own flattened engine with
//! BehaviorTree.CPP's semantics, and keeps bonsai-bt as the reference for the semantics both share:
//! the differential test (`tests/integration/bonsai.rs`, in the `sous` crate's integration tests)
//! compiles each loaded tree ([`tree::load::PlanNode`]) to a `bonsai_bt::Behavior`, ticks both on the
//! same generated trees and compares. This crate does not depend on bonsai-bt.

pub mod bench;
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
pub mod setup;
pub mod summary;
pub mod tree;

pub use diag::{Diagnostic, Diagnostics};
pub use registry::{Origin, Registry};
pub use tree::load::{LoadOptions, LoadedTree, load_tree};
