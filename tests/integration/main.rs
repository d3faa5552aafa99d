//! End-to-end tests of sous, in one test binary: tick semantics through the executor, malformed trees,
//! plugins over the C ABI, and the `sous` command line.

#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

mod bonsai;
mod cli;
mod cutting;
mod engine;
mod malformed;
mod plugins;
mod support;
