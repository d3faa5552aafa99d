//! A plugin built for sous plugin ABI 1.0, the version before this one.
//!
//! Its entry point returns a table laid out as ABI 1.0 laid it out (magic, version 1.0, the table's
//! size, name, version, compiler hint, node count, node array). The host must refuse it with a
//! message naming both versions, before reading anything past the table's header.

use sous_plugin_sdk::ABI_MAGIC;
use std::ffi::c_char;

/// The plugin table of sous plugin ABI 1.0.
#[repr(C)]
struct TableV1 {
    magic: u64,
    abi_major: u16,
    abi_minor: u16,
    struct_size: u32,
    name: *const c_char,
    version: *const c_char,
    rustc_hint: *const c_char,
    node_count: u32,
    nodes: *const u8,
}

#[allow(
    unsafe_code,
    reason = "a static of a type with raw pointers needs Sync asserted"
)]
// SAFETY: the table holds only static strings, null pointers and integers, and is never written.
unsafe impl Sync for TableV1 {}

static TABLE: TableV1 = TableV1 {
    magic: ABI_MAGIC,
    abi_major: 1,
    abi_minor: 0,
    struct_size: std::mem::size_of::<TableV1>() as u32,
    name: c"sous.old".as_ptr(),
    version: c"0.1.0".as_ptr(),
    rustc_hint: c"sous-plugin-sdk 0.1.0 (ABI 1.0)".as_ptr(),
    node_count: 0,
    nodes: std::ptr::null(),
};

/// The entry point of ABI 1.0: the same symbol and signature, another table.
#[allow(unsafe_code, reason = "the one exported symbol of the plugin ABI")]
#[unsafe(no_mangle)]
pub extern "C" fn sous_plugin_entry(_host_major: u16, _host_minor: u16) -> *const u8 {
    (&raw const TABLE).cast()
}
