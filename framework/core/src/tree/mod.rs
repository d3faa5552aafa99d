//! Tree files: the format, parameters, loading and checking.
//!
//! | file | job |
//! |---|---|
//! | [`format`](mod@format) | what a decoded tree file is (the AST) |
//! | [`nodes`] | the one table of node names, their arguments and what they decode to |
//! | `decode.rs` | decoding `Tree(…)`'s fields, monitors, sensors, subtrees; binding arguments |
//! | `decode_node.rs` | decoding one node through the node table |
//! | [`load`] | what a loaded tree is, and [`load_tree`](load::load_tree) |
//! | `includes.rs` | reading a file and its includes once each, refusing cycles; collecting subtrees |
//! | `requires.rs` | [`read_requires`] before the registry is complete; checking `requires` |
//! | `overrides.rs` | the tree's parameters with `--set` overrides |
//! | `expand.rs` | the expander: composites, decorators, `Until`, `Wait` |
//! | `leaf.rs` | skills, conditions and their parameter checks; blackboard leaves; `Fail` |
//! | `subtree.rs` | inlining a subtree with its parameters |
//! | `attached.rs` | monitors and sensors |
//! | `loops.rs` | checks of the inlined tree: loops that never take time |
//! | [`params`] | parameter values: `$name` references, literals, schema checks |

pub mod format;
pub mod load;
pub mod nodes;
pub mod params;

mod attached;
mod decode;
mod decode_node;
mod expand;
mod includes;
mod leaf;
mod loops;
mod overrides;
mod requires;
mod subtree;

pub use requires::{Required, read_requires};
#[cfg(test)]
mod tests;
