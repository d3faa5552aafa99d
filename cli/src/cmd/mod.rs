//! One module per subcommand.

pub mod bench_sim;
pub mod dmp;
pub mod features;
pub mod fk;
