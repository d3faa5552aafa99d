//! End-to-end tests of sous, in one test binary: tick semantics through the executor, malformed trees,
//! plugins over the C ABI, and the `sous` command line.

mod engine;
mod malformed;
mod plugins;
mod support;
