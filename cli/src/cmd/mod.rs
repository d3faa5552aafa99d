//! One module per subcommand.

pub mod bench;
pub mod bench_cutting;
pub mod bench_sim;
pub mod collect;
pub mod common;
pub mod demo;
pub mod dmp;
pub mod features;
pub mod fk;
pub mod label;
pub mod model;
pub mod nodes;
pub mod robot;
pub mod run;
pub mod train;
pub mod trial;
pub mod tune;
pub mod validate;
