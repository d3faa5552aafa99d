//! Tree files: the format, parameters, loading and checking.

pub mod format;
pub mod load;
pub mod params;
