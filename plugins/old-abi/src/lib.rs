//! A plugin built for another major version of sous's plugin ABI.
//!
//! Its entry point returns a table with the right magic but ABI major version 0. The host must refuse
//! it before reading anything past the table's header.

use sous_plugin_sdk::{ABI_MAGIC, PluginTable};

/// A `PluginTable` with a foreign ABI version; nothing else in it is meant to be read.
struct OldTable(PluginTable);

#[allow(
    unsafe_code,
    reason = "a static of a type with raw pointers needs Sync asserted"
)]
// SAFETY: the table holds only null pointers and integers, and is never written.
unsafe impl Sync for OldTable {}

static TABLE: OldTable = OldTable(PluginTable {
    magic: ABI_MAGIC,
    abi_major: 0,
    abi_minor: 7,
    struct_size: std::mem::size_of::<PluginTable>() as u32,
    name: std::ptr::null(),
    version: std::ptr::null(),
    rustc_hint: std::ptr::null(),
    node_count: 0,
    nodes: std::ptr::null(),
});

/// The entry point, with a foreign ABI version.
#[allow(unsafe_code, reason = "the one exported symbol of the plugin ABI")]
#[unsafe(no_mangle)]
pub extern "C" fn sous_plugin_entry(_host_major: u16, _host_minor: u16) -> *const PluginTable {
    &TABLE.0
}
