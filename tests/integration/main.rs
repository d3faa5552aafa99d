//! End-to-end tests of sous, in one test binary: tick semantics through the executor, malformed trees,
//! plugins over the C ABI, the `sous` command line, and every built-in node kind built from its schema
//! alone.

#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

mod bonsai;
mod cli;
mod cutting;
mod engine;
mod every_node;
mod fuzz;
mod hostile;
mod learning;
mod malformed;
mod model;
mod plugins;
mod support;
mod tune;
