//! Fuzzing of every loader of user files, bounded so that CI runs it in `cargo test`.
//!
//! Each loader (tree files with their includes, `--set` overrides and `$param` interpolation; robot
//! setup files; URDF; food files; fitted-DMP files; demonstration CSV; WAV; the plugin boundary's
//! byte records) is fed, in-process through its public Rust API, inputs drawn by [proptest] from a
//! fixed seed: structure-aware mutations of the valid files of the repository (a number replaced by
//! NaN, inf, 0, a huge integer…, tokens and lines deleted, duplicated or swapped, a truncation, a
//! splice of two files, flipped bytes, deep nesting) and raw bytes. The property is the same for
//! every loader: it returns, within [`TIME_LIMIT`], without panicking and without allocating more
//! than [`SOFT_MEMORY_LIMIT`], and a refusal has a message. Many mutations are valid files; nothing
//! asserts that they are refused.
//!
//! A failure is shrunk by proptest, then cut down further by removing chunks of the input while it
//! still fails the same way, and written under `target/tmp/fuzz-found/LOADER/`; copied to
//! `tests/fixtures/fuzz/LOADER/NAME` it becomes a case of [`fuzz_regressions`]. `docs/fuzzing.md`
//! says how to run longer. Every case's input is also written to `target/tmp/fuzz-last/LOADER`
//! before it runs, so that an abort no test can catch (a stack overflow, an allocation refused
//! above [`HARD_MEMORY_LIMIT`]) leaves the input that caused it.

#![expect(
    unsafe_code,
    reason = "a counting global allocator is the only way to observe how much a loader allocates"
)]

use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestCaseError, TestError, TestRunner};
use sous_api::BackendInfo;
use sous_framework::build::build_tree;
use sous_framework::{LoadOptions, Registry, load_tree};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Once, OnceLock, mpsc};
use std::time::{Duration, Instant};

use sous_plugin_sdk::codec;

/// The seed of every loader's case stream (`PROPTEST_RNG_SEED` overrides it).
const SEED: u64 = 0x5005_f022;
/// How long one case may take (the dev profile, on a loaded 2-core machine).
const TIME_LIMIT: Duration = Duration::from_secs(10);
/// Live bytes a loader may hold at once on top of what it held when it started: the inputs are at
/// most tens of kilobytes, so a loader over this has been told a size it should not have believed.
const SOFT_MEMORY_LIMIT: usize = 64 << 20;
/// Past this the allocator refuses, so that a loader without a bound aborts the test binary (leaving
/// its input in `fuzz-last`) rather than exhausting the machine.
const HARD_MEMORY_LIMIT: usize = 2 << 30;
/// The stack of a case's thread: the `sous` binary runs a loader on its main thread (8 MiB).
const STACK: usize = 8 << 20;

// ---------------------------------------------------------------------------------------------
// Observing a case: allocations, panics, time.

thread_local! {
    /// Whether this thread runs a case (its allocations are counted, its panics recorded).
    static IN_CASE: Cell<bool> = const { Cell::new(false) };
    static LIVE: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
    static PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn in_case() -> bool {
    IN_CASE.try_with(Cell::get).unwrap_or(false)
}

/// Counts `size` more live bytes; false when that would pass the hard limit.
fn grow(size: usize) -> bool {
    let live = LIVE.with(Cell::get).saturating_add(size);
    if live > HARD_MEMORY_LIMIT {
        return false;
    }
    LIVE.with(|l| l.set(live));
    PEAK.with(|p| p.set(p.get().max(live)));
    true
}

fn shrink(size: usize) {
    LIVE.with(|l| l.set(l.get().saturating_sub(size)));
}

struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator, or refused with a null pointer
// (which the contract allows); the thread-local counters are const-initialised cells without
// destructors, so touching them never allocates or re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if in_case() && !grow(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if in_case() && !grow(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if in_case() {
            shrink(layout.size());
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if in_case() {
            if new_size > layout.size() {
                if !grow(new_size - layout.size()) {
                    return std::ptr::null_mut();
                }
            } else {
                shrink(layout.size() - new_size);
            }
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Records the panics of case threads (message and location) instead of printing them; every other
/// thread's panic goes to the hook that was there before.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !in_case() {
                return previous(info);
            }
            let payload = info.payload();
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(a panic without a message)".into());
            let at = info
                .location()
                .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()))
                .unwrap_or_default();
            PANIC.with(|p| *p.borrow_mut() = Some(format!("`{message}` at {at}")));
        }));
    });
}

/// What a loader made of an input.
#[derive(Debug)]
enum Outcome {
    /// Loaded (and what the command line does next with it worked too).
    Loaded,
    /// Refused, with this message.
    Refused(String),
    /// Loaded, but something every loaded file must allow failed: a bug.
    Broken(String),
}

impl<E: std::fmt::Display> From<Result<(), E>> for Outcome {
    fn from(r: Result<(), E>) -> Self {
        match r {
            Ok(()) => Outcome::Loaded,
            Err(e) => Outcome::Refused(e.to_string()),
        }
    }
}

/// How a case failed the property.
#[derive(Debug, Clone, PartialEq)]
enum Problem {
    Panic(String),
    Hang,
    Memory(usize),
    EmptyMessage,
    Broken(String),
}

impl Problem {
    /// What two failures must share to be "the same" while an input is cut down.
    fn signature(&self) -> String {
        match self {
            // The location, not the message: a message often quotes the input.
            Problem::Panic(m) => m.rsplit(" at ").next().unwrap_or(m).to_string(),
            Problem::Hang => "hang".into(),
            Problem::Memory(_) => "memory".into(),
            Problem::EmptyMessage => "empty".into(),
            Problem::Broken(_) => "broken".into(),
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::Panic(m) => write!(f, "panicked: {m}"),
            Problem::Hang => write!(f, "did not return within {TIME_LIMIT:?}"),
            Problem::Memory(peak) => write!(
                f,
                "held {:.1} MiB at once (the limit is {} MiB)",
                *peak as f64 / f64::from(1 << 20),
                SOFT_MEMORY_LIMIT >> 20
            ),
            Problem::EmptyMessage => write!(f, "refused the input with an empty message"),
            Problem::Broken(m) => write!(f, "{m}"),
        }
    }
}

static CASE_NUMBER: AtomicUsize = AtomicUsize::new(0);

/// Runs `load` on `input` on a thread of its own, under the property. A hung case's thread is left
/// behind (it cannot be stopped); the test fails anyway.
fn run_case(target: &Target, input: &[u8]) -> Result<Outcome, Problem> {
    install_panic_hook();
    let last = tmp().join("fuzz-last");
    let _ = std::fs::create_dir_all(&last);
    let _ = std::fs::write(last.join(target.name), input);
    let data = input.to_vec();
    let load = target.load;
    let (tx, rx) = mpsc::channel();
    let n = CASE_NUMBER.fetch_add(1, Ordering::Relaxed);
    std::thread::Builder::new()
        .name(format!("fuzz-{}-{n}", target.name))
        .stack_size(STACK)
        .spawn(move || {
            LIVE.with(|l| l.set(0));
            PEAK.with(|p| p.set(0));
            PANIC.with(|p| p.borrow_mut().take());
            IN_CASE.with(|c| c.set(true));
            let result = std::panic::catch_unwind(|| load(&data));
            let peak = PEAK.with(Cell::get);
            let result = result.map_err(|_| {
                PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_else(|| "(no message recorded)".into())
            });
            IN_CASE.with(|c| c.set(false));
            let _ = tx.send((result, peak));
        })
        .expect("a thread for the case");
    match rx.recv_timeout(TIME_LIMIT) {
        Ok((Err(panic), _)) => Err(Problem::Panic(panic)),
        Ok((Ok(_), peak)) if peak > SOFT_MEMORY_LIMIT => Err(Problem::Memory(peak)),
        Ok((Ok(Outcome::Refused(m)), _)) if m.trim().is_empty() => Err(Problem::EmptyMessage),
        Ok((Ok(Outcome::Broken(m)), _)) => Err(Problem::Broken(m)),
        Ok((Ok(outcome), _)) => Ok(outcome),
        Err(_) => Err(Problem::Hang),
    }
}

// ---------------------------------------------------------------------------------------------
// Inputs: mutations of the repository's files.

/// One change to an input. Indices are taken modulo what they index, so that every edit applies to
/// every input and proptest can shrink them towards the first token, line or byte.
#[derive(Debug, Clone)]
enum Edit {
    /// The n-th number (anywhere, strings included) replaced.
    Number(usize, String),
    /// The n-th string literal's contents replaced.
    Text(usize, String),
    DeleteToken(usize),
    DuplicateToken(usize),
    SwapTokens(usize, usize),
    InsertToken(usize, String),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Truncate(usize),
    Flip(usize, u8),
    /// This input up to a byte, then another seed from a byte on.
    Splice(usize, usize, usize),
    /// The n-th token wrapped in this many levels of the format's brackets.
    Nest(usize, usize),
    /// A little-endian word of `width` bytes written at a byte.
    Word(usize, u32, usize),
    DeleteRange(usize, usize),
    DuplicateRange(usize, usize),
}

/// The tokens of RON or XML text, as byte ranges: strings, words (names and numbers), comments, and
/// single bytes of punctuation.
fn tokens(b: &[u8]) -> Vec<std::ops::Range<usize>> {
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'.';
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let start = i;
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if c == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i = (i + 1).min(b.len());
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if word(c) || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            i += 1;
            while i < b.len()
                && (word(b[i]) || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
        } else {
            i += 1;
        }
        out.push(start..i);
    }
    out
}

/// The numeric literals of a text, wherever they are (inside XML attributes too).
fn numbers(b: &[u8]) -> Vec<std::ops::Range<usize>> {
    let digit = |i: usize| b.get(i).is_some_and(u8::is_ascii_digit);
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let starts = digit(i) || (matches!(b[i], b'-' | b'.') && digit(i + 1));
        if after_word || !starts {
            i += 1;
            continue;
        }
        let start = i;
        if b[i] == b'-' {
            i += 1;
        }
        while digit(i) || b.get(i) == Some(&b'.') {
            i += 1;
        }
        if matches!(b.get(i), Some(b'e' | b'E')) {
            let mut j = i + 1;
            if matches!(b.get(j), Some(b'-' | b'+')) {
                j += 1;
            }
            if digit(j) {
                i = j;
                while digit(i) {
                    i += 1;
                }
            }
        }
        out.push(start..i);
    }
    out
}

fn lines(b: &[u8]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push(start..i + 1);
            start = i + 1;
        }
    }
    if start < b.len() {
        out.push(start..b.len());
    }
    out
}

fn pick<T: Clone>(items: &[T], n: usize) -> Option<T> {
    (!items.is_empty()).then(|| items[n % items.len()].clone())
}

fn replace(b: &mut Vec<u8>, r: std::ops::Range<usize>, with: &[u8]) {
    b.splice(r, with.iter().copied());
}

/// Swaps two non-overlapping ranges, `a` before `b`.
fn swap(buf: &mut Vec<u8>, a: std::ops::Range<usize>, b: std::ops::Range<usize>) {
    let (a, b) = if a.start <= b.start { (a, b) } else { (b, a) };
    if a.end > b.start {
        return;
    }
    let mut out = buf[..a.start].to_vec();
    out.extend_from_slice(&buf[b.clone()]);
    out.extend_from_slice(&buf[a.end..b.start]);
    out.extend_from_slice(&buf[a.clone()]);
    out.extend_from_slice(&buf[b.end..]);
    *buf = out;
}

impl Edit {
    fn apply(&self, b: &mut Vec<u8>, seeds: &[Vec<u8>], nest: (&str, &str)) {
        let len = b.len();
        let at = |n: usize| n % (len + 1);
        match self {
            Edit::Number(n, with) => {
                if let Some(r) = pick(&numbers(b), *n) {
                    replace(b, r, with.as_bytes());
                }
            }
            Edit::Text(n, with) => {
                let strings: Vec<_> = tokens(b)
                    .into_iter()
                    .filter(|r| b[r.start] == b'"' && r.len() >= 2)
                    .collect();
                if let Some(r) = pick(&strings, *n) {
                    replace(b, r.start + 1..r.end - 1, with.as_bytes());
                }
            }
            Edit::DeleteToken(n) => {
                if let Some(r) = pick(&tokens(b), *n) {
                    replace(b, r, b"");
                }
            }
            Edit::DuplicateToken(n) => {
                if let Some(r) = pick(&tokens(b), *n) {
                    let copy = b[r.clone()].to_vec();
                    replace(b, r.end..r.end, &copy);
                }
            }
            Edit::SwapTokens(i, j) => {
                let t = tokens(b);
                if let (Some(x), Some(y)) = (pick(&t, *i), pick(&t, *j)) {
                    swap(b, x, y);
                }
            }
            Edit::InsertToken(n, with) => {
                let t = tokens(b);
                let pos = pick(&t, *n).map_or(len, |r| r.start);
                replace(b, pos..pos, format!("{with} ").as_bytes());
            }
            Edit::DeleteLine(n) => {
                if let Some(r) = pick(&lines(b), *n) {
                    replace(b, r, b"");
                }
            }
            Edit::DuplicateLine(n) => {
                if let Some(r) = pick(&lines(b), *n) {
                    let copy = b[r.clone()].to_vec();
                    replace(b, r.end..r.end, &copy);
                }
            }
            Edit::SwapLines(i, j) => {
                let l = lines(b);
                if let (Some(x), Some(y)) = (pick(&l, *i), pick(&l, *j)) {
                    swap(b, x, y);
                }
            }
            Edit::Truncate(n) => b.truncate(at(*n)),
            Edit::Flip(n, mask) => {
                if len > 0 {
                    b[n % len] ^= mask;
                }
            }
            Edit::Splice(other, n, from) => {
                if let Some(o) = pick(seeds, *other) {
                    b.truncate(at(*n));
                    b.extend_from_slice(&o[from % (o.len() + 1)..]);
                }
            }
            Edit::Nest(n, depth) => {
                if let Some(r) = pick(&tokens(b), *n) {
                    replace(b, r.end..r.end, nest.1.repeat(*depth).as_bytes());
                    replace(b, r.start..r.start, nest.0.repeat(*depth).as_bytes());
                }
            }
            Edit::Word(n, value, width) => {
                let width = (*width).clamp(1, 4);
                if len >= width {
                    let p = n % (len - width + 1);
                    b[p..p + width].copy_from_slice(&value.to_le_bytes()[..width]);
                }
            }
            Edit::DeleteRange(n, k) => {
                let s = at(*n);
                let e = (s + k).min(len);
                replace(b, s..e, b"");
            }
            Edit::DuplicateRange(n, k) => {
                let s = at(*n);
                let e = (s + k).min(len);
                let copy = b[s..e].to_vec();
                replace(b, e..e, &copy);
            }
        }
    }
}

/// Numbers a loader must survive.
const NUMBERS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "0",
    "-0",
    "0.0",
    "-0.0",
    "1",
    "-1",
    "2",
    "7",
    "1e300",
    "-1e300",
    "1e-300",
    "1e309",
    "-1e309",
    "5e-324",
    "1.7976931348623157e308",
    "255",
    "256",
    "65536",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "-9223372036854775809",
    "18446744073709551615",
    "18446744073709551616",
    "340282366920938463463374607431768211456",
    "1e",
    "1.",
    ".5",
    "-",
    "0x1F",
    "1_000",
    "00012",
];

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => select(NUMBERS).prop_map(String::from),
        2 => any::<f64>().prop_map(|v| format!("{v:?}")),
        1 => any::<i64>().prop_map(|v| v.to_string()),
        1 => any::<u64>().prop_map(|v| v.to_string()),
        1 => (1usize..400).prop_map(|n| "9".repeat(n)),
    ]
}

/// String contents a loader must survive: references, paths, names of the shipped files.
const TEXTS: &[&str] = &[
    "",
    "$",
    "$$",
    "$x",
    "-$speed",
    "$speed",
    "$food",
    "$food$food$food$food",
    "foods/$food.ron",
    "-$",
    "$-",
    "\\u{0}",
    "\\",
    "fuzz.ron",
    "localize.ron",
    "cut.ron",
    "../trees/cut.ron",
    "/",
    ".",
    "..",
    "knife",
    "tong",
    "panda_link0",
    "panda_link8",
    "panda_hand",
    "cucumber",
    "Knife",
    "é",
    "\u{202e}",
    "sous.motion",
    "sous.core",
    "test",
    "move_to",
    "z",
    "contact_z",
];

fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => select(TEXTS).prop_map(String::from),
        2 => "\\PC{0,12}",
        1 => (1usize..5000).prop_map(|n| "a".repeat(n)),
    ]
}

/// What a text format's inputs are made of.
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// A text format: tokens to insert and the brackets to nest with.
    Text {
        dict: &'static [&'static str],
        nest: (&'static str, &'static str),
    },
    /// A binary format: byte offsets worth overwriting.
    Binary { offsets: &'static [usize] },
}

const RON_TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "'",
    "#",
    "r#\"",
    "/*",
    "//",
    "\\",
    "Some(",
    "None",
    "true",
    "false",
    "()",
    "\"$speed\"",
    "\"$\"",
    "Sequence([",
    "Fallback([])",
    "Parallel(All, [])",
    "Repeat(Succeed)",
    "Repeat(4294967295, Succeed)",
    "Retry(18446744073709551615, Fail)",
    "Wait(1e300)",
    "Wait(-1)",
    "Wait(NaN)",
    "Timeout(-1, Succeed)",
    "Until(Succeed, Succeed)",
    "SubTree(\"approach\", {})",
    "SubTree(\"fuzz\", {})",
    "include: [\"fuzz.ron\"],",
    "include: [\"cut.ron\"],",
    "include: [\"localize.ron\", \"localize.ron\"],",
    "subtrees: { \"fuzz\": Subtree(root: SubTree(\"fuzz\", {})) },",
    "params: { \"a\": \"$a\" },",
    "Set(\"k\", 1)",
    "Condition(key: \"k\", gt: NaN)",
    "Skill(\"move_to\", ())",
    "Monitor(\"force.threshold\", ())",
    "Arm(",
    "Mode(hz: 1e9, zeta: 0.5, gain: 1.0),",
    "<",
    ">",
];

const XML_TOKENS: &[&str] = &[
    "<",
    ">",
    "</",
    "/>",
    "=",
    "\"",
    "<link name=\"x\"/>",
    "<link name=\"panda_link0\"/>",
    "<joint name=\"j\" type=\"revolute\"><parent link=\"x\"/><child link=\"x\"/></joint>",
    "<joint name=\"j\" type=\"fixed\"><parent link=\"panda_link8\"/><child link=\"panda_link0\"/></joint>",
    "<joint name=\"j\" type=\"floating\">",
    "<limit lower=\"1\" upper=\"-1\" velocity=\"0\" effort=\"0\"/>",
    "<axis xyz=\"0 0 0\"/>",
    "<origin xyz=\"NaN 0 0\" rpy=\"0 0 1e309\"/>",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "&amp;",
    "&#0;",
    "&#xFFFFFFFF;",
    "&unknown;",
    "<!DOCTYPE r [<!ENTITY a \"aaaaaaaaaa\">]>",
    "<?xml version=\"1.0\"?>",
    "<robot name=\"r\">",
    "</robot>",
];

/// An input: a mutated seed file or raw bytes, with (for trees) the `--set` overrides and the
/// `--library` flag, written into the input as comments the tree loader ignores.
#[derive(Debug, Clone)]
enum Input {
    Mutated {
        seed: usize,
        edits: Vec<Edit>,
    },
    Raw(Vec<u8>),
    /// A tree whose parameter defaults interpolate the previous one `fanout` times, `depth` deep.
    ParamBomb {
        fanout: usize,
        depth: usize,
    },
    /// A tree whose subtrees each use the previous one `fanout` times, `depth` deep.
    SubtreeBomb {
        fanout: usize,
        depth: usize,
    },
}

/// The comment line that gives a tree case a `--set` override.
const SET_PREFIX: &str = "// fuzz-set: ";
/// The comment line that loads a tree case as a library of subtrees (`sous validate` of one).
const LIBRARY_LINE: &str = "// fuzz-library";

impl Input {
    fn bytes(&self, target: &Target, seeds: &[Vec<u8>]) -> Vec<u8> {
        match self {
            Input::Mutated { seed, edits } => {
                let mut b = seeds[seed % seeds.len()].clone();
                let nest = match target.kind {
                    Kind::Text { nest, .. } => nest,
                    Kind::Binary { .. } => ("", ""),
                };
                for e in edits {
                    e.apply(&mut b, seeds, nest);
                }
                b
            }
            Input::Raw(b) => b.clone(),
            Input::ParamBomb { fanout, depth } => {
                let mut params = vec!["\"p0\": \"xxxxxxxx\"".to_string()];
                for d in 1..=*depth {
                    params.push(format!(
                        "\"p{d}\": \"{}\"",
                        format!("$p{}", d - 1).repeat(*fanout)
                    ));
                }
                format!(
                    "Tree(params: {{ {} }}, root: Fail(\"$p{depth}\"))\n",
                    params.join(", ")
                )
                .into_bytes()
            }
            Input::SubtreeBomb { fanout, depth } => {
                let mut subtrees = vec!["\"s0\": Subtree(root: Wait(0.001))".to_string()];
                for d in 1..=*depth {
                    let uses = vec![format!("SubTree(\"s{}\", {{}})", d - 1); *fanout];
                    subtrees.push(format!(
                        "\"s{d}\": Subtree(root: Sequence([{}]))",
                        uses.join(", ")
                    ));
                }
                format!(
                    "Tree(subtrees: {{ {} }}, root: SubTree(\"s{depth}\", {{}}))\n",
                    subtrees.join(", ")
                )
                .into_bytes()
            }
        }
    }
}

fn edit(kind: Kind, nseeds: usize) -> BoxedStrategy<Edit> {
    let i = any::<usize>;
    let common = prop_oneof![
        1 => i().prop_map(Edit::Truncate),
        2 => (i(), 1u8..=255).prop_map(|(n, m)| Edit::Flip(n, m)),
        1 => (0..nseeds, i(), i()).prop_map(|(o, n, f)| Edit::Splice(o, n, f)),
        1 => (i(), 1usize..64).prop_map(|(n, k)| Edit::DeleteRange(n, k)),
        1 => (i(), 1usize..64).prop_map(|(n, k)| Edit::DuplicateRange(n, k)),
    ];
    match kind {
        Kind::Text { dict, .. } => prop_oneof![
            6 => (i(), number()).prop_map(|(n, s)| Edit::Number(n, s)),
            3 => (i(), text()).prop_map(|(n, s)| Edit::Text(n, s)),
            1 => i().prop_map(Edit::DeleteToken),
            1 => i().prop_map(Edit::DuplicateToken),
            1 => (i(), i()).prop_map(|(a, b)| Edit::SwapTokens(a, b)),
            3 => (i(), select(dict)).prop_map(|(n, s)| Edit::InsertToken(n, s.to_string())),
            1 => i().prop_map(Edit::DeleteLine),
            1 => i().prop_map(Edit::DuplicateLine),
            1 => (i(), i()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
            1 => (i(), prop_oneof![1usize..8, 100usize..3000]).prop_map(|(n, d)| Edit::Nest(n, d)),
            4 => common,
        ]
        .boxed(),
        Kind::Binary { offsets } => {
            let word = prop_oneof![
                select(
                    &[
                        0u32,
                        1,
                        2,
                        3,
                        0xff,
                        0x100,
                        0xffff,
                        0x1_0000,
                        0x7fff_ffff,
                        0x8000_0000,
                        0xffff_ffff
                    ][..]
                ),
                any::<u32>(),
            ];
            let place = prop_oneof![select(offsets), i()];
            prop_oneof![
                4 => (place, word, prop_oneof![Just(1usize), Just(2), Just(4)])
                    .prop_map(|(n, v, w)| Edit::Word(n, v, w)),
                4 => common,
            ]
            .boxed()
        }
    }
}

fn input(target: &Target, nseeds: usize) -> BoxedStrategy<Input> {
    let mutated = (
        0..nseeds,
        prop::collection::vec(edit(target.kind, nseeds), 1..=4),
    )
        .prop_map(|(seed, edits)| Input::Mutated { seed, edits });
    let raw = prop::collection::vec(any::<u8>(), 0..512).prop_map(Input::Raw);
    if target.name != "tree" {
        return prop_oneof![9 => mutated, 1 => raw].boxed();
    }
    // At most 2^27 bytes of interpolated text (8 bytes times fanout^depth), so that a loader without
    // a bound passes the soft memory limit well before the hard one.
    let bomb = (2usize..=16, 1usize..=40).prop_map(|(f, mut d)| {
        while d > 1 && f.checked_pow(d as u32).is_none_or(|p| p > 1 << 24) {
            d -= 1;
        }
        (f, d)
    });
    let param_bombs = if is_open(PARAM_BOMB) { 0 } else { 1 };
    prop_oneof![
        16 => mutated,
        2 => raw,
        param_bombs => bomb.clone().prop_map(|(fanout, depth)| Input::ParamBomb { fanout, depth }),
        1 => bomb.prop_map(|(fanout, depth)| Input::SubtreeBomb { fanout, depth: depth * 2 }),
    ]
    .boxed()
}

/// Tree cases also draw `--set` overrides and the library flag.
fn with_flags(target: &Target, nseeds: usize) -> BoxedStrategy<(Input, Vec<String>)> {
    if target.name != "tree" {
        return input(target, nseeds).prop_map(|i| (i, Vec::new())).boxed();
    }
    let names = select(
        &[
            "food",
            "phi_from",
            "slices",
            "thickness",
            "speed",
            "depth",
            "clearance",
            "max",
            "x",
        ][..],
    );
    let value = prop_oneof![number(), text(), select(RON_TOKENS).prop_map(String::from)];
    let set = (names, value).prop_map(|(n, v)| format!("{SET_PREFIX}{n}={v}\n"));
    let library = prop_oneof![3 => Just(None), 1 => Just(Some(format!("{LIBRARY_LINE}\n")))];
    (
        input(target, nseeds),
        prop::collection::vec(set, 0..=2),
        library,
    )
        .prop_map(|(i, mut sets, library)| {
            sets.extend(library);
            (i, sets)
        })
        .boxed()
}

// ---------------------------------------------------------------------------------------------
// The loaders.

/// A loader under test.
#[derive(Debug)]
struct Target {
    /// Its name, and its folder under `tests/fixtures/fuzz/`.
    name: &'static str,
    kind: Kind,
    /// The valid files it starts from.
    seeds: fn() -> Vec<Vec<u8>>,
    load: fn(&[u8]) -> Outcome,
    /// Cases per CI run.
    cases: u32,
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn tmp() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
}

fn read(rel: &str) -> Vec<u8> {
    std::fs::read(repo().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn files(dir: &str, ext: &str) -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(repo().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(ext))
        .collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// A fresh folder for one case.
fn case_dir(what: &str) -> PathBuf {
    let n = CASE_NUMBER.fetch_add(1, Ordering::Relaxed);
    let dir = tmp()
        .join("fuzz-work")
        .join(format!("{what}-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The built-in packages and the simulator, as `sous` has them.
fn registry() -> &'static Registry {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(crate::support::builtin_registry)
}

/// The robot of `robots/sim.ron`, which tree cases are checked against.
fn sim_info() -> &'static BackendInfo {
    static INFO: OnceLock<BackendInfo> = OnceLock::new();
    INFO.get_or_init(|| {
        registry()
            .describe_setup(&repo().join("robots/sim.ron"))
            .unwrap()
            .info
    })
}

/// A tree file as `sous validate` takes it: loaded with its includes (the repository's trees beside
/// it) and overrides, checked against the simulator, then built.
fn load_tree_case(bytes: &[u8]) -> Outcome {
    let dir = case_dir("tree");
    for name in ["cut.ron", "chop.ron", "localize.ron", "touch.ron"] {
        std::fs::write(dir.join(name), read(&format!("trees/{name}"))).unwrap();
    }
    let path = dir.join("fuzz.ron");
    std::fs::write(&path, bytes).unwrap();
    let text = String::from_utf8_lossy(bytes);
    let overrides = text
        .lines()
        .filter_map(|l| l.strip_prefix(SET_PREFIX))
        .filter_map(|s| s.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let options = LoadOptions {
        overrides,
        optional_overrides: Vec::new(),
        backend: Some(sim_info().clone()),
        library: text.lines().any(|l| l == LIBRARY_LINE),
    };
    let outcome = match load_tree(&path, registry(), &options) {
        Err(d) => Outcome::Refused(d.to_string()),
        Ok(tree) => match build_tree(&tree, registry(), sim_info(), &repo()) {
            Err(d) => Outcome::Refused(d.to_string()),
            Ok(_) => Outcome::Loaded,
        },
    };
    let _ = std::fs::remove_dir_all(&dir);
    outcome
}

/// A setup file: parsed from text, described through the registry as `sous validate --robot` does,
/// and opened as `sous run` does (with the repository's URDF and foods beside it).
fn load_setup_case(bytes: &[u8]) -> Outcome {
    let dir = case_dir("setup");
    let robots = dir.join("robots");
    std::fs::create_dir_all(&robots).unwrap();
    std::fs::write(robots.join("panda.urdf"), read("robots/panda.urdf")).unwrap();
    let _ = std::os::unix::fs::symlink(repo().join("foods"), dir.join("foods"));
    let path = robots.join("fuzz.ron");
    std::fs::write(&path, bytes).unwrap();
    let text = String::from_utf8_lossy(bytes);
    let outcome = (|| {
        if let Err(e) = sous_sim::SimSetup::from_str(&text, &path) {
            return Outcome::Refused(e.to_string());
        }
        if let Err(e) = registry().describe_setup(&path) {
            return Outcome::Refused(e.message);
        }
        let options = sous_sim::SimOptions {
            seed: 7,
            ..Default::default()
        };
        sous_sim::SimBackend::from_setup_file_with(&path, &options)
            .map(|_| ())
            .into()
    })();
    let _ = std::fs::remove_dir_all(&dir);
    outcome
}

/// A URDF, and the chain and forward kinematics to every link of it.
fn load_urdf_case(bytes: &[u8]) -> Outcome {
    let text = String::from_utf8_lossy(bytes);
    let model = match sous_kinematics::RobotModel::from_urdf_str(&text, "fuzz.urdf") {
        Ok(m) => m,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    for link in model.links() {
        if let Ok(chain) = model.chain_to(link) {
            let q = vec![0.1; chain.dof()];
            let _ = chain.fk(&q);
            let _ = chain.jacobian(&q);
        }
    }
    Outcome::Loaded
}

/// A food file, and an instance of it drawn as the simulator draws one.
fn load_food_case(bytes: &[u8]) -> Outcome {
    use rand::SeedableRng;
    let text = String::from_utf8_lossy(bytes);
    let food = match sous_sim::FoodSpec::from_str(&text, Path::new("fuzz.ron")) {
        Ok(f) => f,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let instance = sous_sim::FoodInstance::draw(&food, [0.5, 0.0], &mut rng);
    for x in [-1.0, 0.0, 0.4, 0.5, 0.6, 1.0] {
        let _ = instance.section(x);
    }
    Outcome::Loaded
}

/// A fitted-DMP file, and a stroke chain of it stepped as the slicing skill steps it.
fn load_dmp_case(bytes: &[u8]) -> Outcome {
    let text = String::from_utf8_lossy(bytes);
    let dmp = match sous_slice_dmp::SliceDmp::from_ron_str(&text, "fuzz.dmp.ron") {
        Ok(d) => d,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let mut chain = match sous_slice_dmp::StrokeChain::new(dmp.clone(), dmp.phi, 0.001) {
        Ok(c) => c,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    for _ in 0..chain.steps_per_stroke().min(2000) {
        let _ = chain.step();
    }
    Outcome::Loaded
}

/// A demonstration CSV, fitted as `sous dmp fit` fits it; a fitted DMP must read back.
fn load_csv_case(bytes: &[u8]) -> Outcome {
    use sous_slice_dmp::{FitOptions, SliceDmp, Trajectory, fit_slice_dmp};
    let text = String::from_utf8_lossy(bytes);
    let demo = match Trajectory::from_csv_str(&text, "fuzz.csv") {
        Ok(d) => d,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let fitted = match fit_slice_dmp(&[demo], &FitOptions::default()) {
        Ok(f) => f,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    if let Err(e) = fitted.dmp.validate() {
        return Outcome::Refused(e.to_string());
    }
    match fitted
        .dmp
        .to_ron_string()
        .and_then(|t| SliceDmp::from_ron_str(&t, "fitted.dmp.ron"))
    {
        Ok(_) => Outcome::Loaded,
        Err(e) => Outcome::Broken(format!("a fitted, valid DMP does not read back: {e}")),
    }
}

/// A WAV file, and its features as `sous features` computes them (0.1 s windows).
fn load_wav_case(bytes: &[u8]) -> Outcome {
    let audio = match sous_features::wav::read_wav_from(std::io::Cursor::new(bytes)) {
        Ok(a) => a,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    sous_features::wav::analyse(&audio, 4410, 4410)
        .map(|_| ())
        .into()
}

/// A buffer of plugin records decoded as the host decodes a plugin's output, and as one value.
fn load_codec_case(bytes: &[u8]) -> Outcome {
    let mut reader = codec::Reader::new(bytes);
    let mut records = 0;
    let outcome = loop {
        match reader.next_record() {
            Ok(None) => break Outcome::Loaded,
            Ok(Some(_)) => {
                records += 1;
                if records > bytes.len() {
                    break Outcome::Broken("more records than bytes".into());
                }
            }
            Err(e) => break Outcome::Refused(e.to_string()),
        }
    };
    let _ = codec::Reader::new(bytes).value();
    outcome
}

/// WAV files of every sample format `read_wav` takes, 4500 frames (one 0.1 s window) each.
fn wav_seeds() -> Vec<Vec<u8>> {
    [
        (1u16, 1u16, 16u16),
        (3, 2, 32),
        (1, 1, 24),
        (1, 2, 8),
        (1, 1, 32),
    ]
    .iter()
    .map(|&(format, channels, bits)| wav(format, channels, bits, 4500))
    .collect()
}

/// A canonical 44-byte-header WAV of a 440 Hz sine.
fn wav(format: u16, channels: u16, bits: u16, frames: usize) -> Vec<u8> {
    let rate = 44_100u32;
    let bytes = usize::from(bits / 8);
    let mut data = Vec::new();
    for k in 0..frames {
        let v = 0.5 * (2.0 * std::f64::consts::PI * 440.0 * k as f64 / f64::from(rate)).sin();
        for _ in 0..channels {
            match (format, bits) {
                (3, _) => data.extend_from_slice(&(v as f32).to_le_bytes()),
                (_, 8) => data.push((128.0 + v * 127.0) as u8),
                _ => {
                    let s = (v * f64::from(1u32 << (bits - 1))) as i32;
                    data.extend_from_slice(&s.to_le_bytes()[..bytes]);
                }
            }
        }
    }
    let block = u32::from(channels) * u32::from(bits / 8);
    let mut w = Vec::new();
    w.extend_from_slice(b"RIFF");
    w.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
    w.extend_from_slice(b"WAVEfmt ");
    w.extend_from_slice(&16u32.to_le_bytes());
    w.extend_from_slice(&format.to_le_bytes());
    w.extend_from_slice(&channels.to_le_bytes());
    w.extend_from_slice(&rate.to_le_bytes());
    w.extend_from_slice(&(rate * block).to_le_bytes());
    w.extend_from_slice(&(block as u16).to_le_bytes());
    w.extend_from_slice(&bits.to_le_bytes());
    w.extend_from_slice(b"data");
    w.extend_from_slice(&(data.len() as u32).to_le_bytes());
    w.extend_from_slice(&data);
    w
}

/// Buffers of every record and value kind, as a plugin or the host writes them.
fn codec_seeds() -> Vec<Vec<u8>> {
    use sous_api::nalgebra::Isometry3;
    use sous_api::{ClassProbabilities, Value};
    let values = [
        Value::Bool(true),
        Value::Number(-1.5),
        Value::Text("hit_food".into()),
        Value::Vector(vec![0.0, 1.0, 2.0]),
        Value::Pose(Isometry3::identity()),
        Value::Classes(ClassProbabilities {
            labels: vec!["apple".into(), "pear".into()],
            p: vec![0.75, 0.25],
        }),
    ];
    let mut seeds = Vec::new();
    for (k, v) in values.iter().enumerate() {
        let mut one = Vec::new();
        codec::put_value(&mut one, v);
        seeds.push(one);
        let mut record = Vec::new();
        codec::put_value_record(&mut record, k as u32, v);
        seeds.push(record);
    }
    let mut all = Vec::new();
    for v in &values {
        codec::put_value_record(&mut all, 3, v);
    }
    codec::put_event_record(&mut all, "contact_z", 2.5);
    codec::put_frame_record(&mut all, &[1.0, -2.0, 3.0]);
    seeds.push(all);
    assert_eq!(seeds[1][0], codec::TAG_VALUE);
    let mut event = Vec::new();
    codec::put_event_record(&mut event, "hit_board", 0.25);
    assert_eq!(event[0], codec::TAG_EVENT);
    seeds.push(event);
    let mut frame = Vec::new();
    codec::put_frame_record(&mut frame, &[0.5; 6]);
    assert_eq!(frame[0], codec::TAG_FRAME);
    seeds.push(frame);
    seeds
}

/// The header fields of a canonical WAV: sizes, format, channels, rate, byte rate, block, bits.
const WAV_OFFSETS: &[usize] = &[4, 16, 20, 22, 24, 28, 32, 34, 40];
/// Where the type bytes, counts and lengths of the codec seeds are.
const CODEC_OFFSETS: &[usize] = &[0, 1, 2, 5, 6, 9, 13];

const TARGETS: &[Target] = &[
    Target {
        name: "tree",
        kind: Kind::Text {
            dict: RON_TOKENS,
            nest: ("Sequence([", "])"),
        },
        seeds: || files("trees", ".ron"),
        load: load_tree_case,
        cases: 400,
    },
    Target {
        name: "setup",
        kind: Kind::Text {
            dict: RON_TOKENS,
            nest: ("[", "]"),
        },
        seeds: || vec![read("robots/sim.ron")],
        load: load_setup_case,
        cases: 256,
    },
    Target {
        name: "urdf",
        kind: Kind::Text {
            dict: XML_TOKENS,
            nest: ("<a>", "</a>"),
        },
        seeds: || vec![read("robots/panda.urdf")],
        load: load_urdf_case,
        cases: 512,
    },
    Target {
        name: "food",
        kind: Kind::Text {
            dict: RON_TOKENS,
            nest: ("(", ")"),
        },
        seeds: || files("foods", ".ron"),
        load: load_food_case,
        cases: 512,
    },
    Target {
        name: "dmp",
        kind: Kind::Text {
            dict: RON_TOKENS,
            nest: ("[", "]"),
        },
        seeds: || vec![read("skills/slice_dmp/stroke.dmp.ron")],
        load: load_dmp_case,
        cases: 512,
    },
    Target {
        name: "csv",
        kind: Kind::Text {
            dict: &[",", "\n", "t,x,y,z\n", "0,0,0,0\n", "NaN", "-", "\r"],
            nest: ("", ""),
        },
        seeds: || files("skills/slice_dmp/demos", ".csv"),
        load: load_csv_case,
        cases: 384,
    },
    Target {
        name: "wav",
        kind: Kind::Binary {
            offsets: WAV_OFFSETS,
        },
        seeds: wav_seeds,
        load: load_wav_case,
        cases: 256,
    },
    Target {
        name: "codec",
        kind: Kind::Binary {
            offsets: CODEC_OFFSETS,
        },
        seeds: codec_seeds,
        load: load_codec_case,
        cases: 1024,
    },
];

fn target(name: &str) -> &'static Target {
    TARGETS
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no fuzz target `{name}`"))
}

// ---------------------------------------------------------------------------------------------
// Running, cutting down and saving.

/// `PROPTEST_CASES` when set, else the target's CI budget; a fixed seed unless `PROPTEST_RNG_SEED`
/// is set; no persistence files (the corpus under `tests/fixtures/fuzz/` is the persistence).
fn config(cases: u32) -> Config {
    let from_env = |var: &str| std::env::var(var).ok().filter(|v| !v.trim().is_empty());
    let defaults = Config::default();
    Config {
        cases: from_env("PROPTEST_CASES")
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(cases),
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: match from_env("PROPTEST_RNG_SEED") {
            Some(_) => defaults.rng_seed,
            None => RngSeed::Fixed(SEED),
        },
        failure_persistence: None,
        max_shrink_iters: 512,
        max_shrink_time: 60_000,
        ..defaults
    }
}

/// Removes chunks of `input` (halves, then quarters, … single bytes) while it still fails like
/// `problem`, for at most a few hundred runs.
fn cut_down(t: &Target, mut input: Vec<u8>, problem: &Problem) -> Vec<u8> {
    if *problem == Problem::Hang {
        return input;
    }
    let started = Instant::now();
    let same = |candidate: &[u8]| matches!(run_case(t, candidate), Err(p) if p.signature() == problem.signature());
    let mut chunk = input.len().div_ceil(2).max(1);
    loop {
        let mut at = 0;
        while at < input.len() {
            if started.elapsed() > Duration::from_secs(60) {
                return input;
            }
            let end = (at + chunk).min(input.len());
            let mut candidate = input[..at].to_vec();
            candidate.extend_from_slice(&input[end..]);
            if same(&candidate) {
                input = candidate;
            } else {
                at = end;
            }
        }
        if chunk == 1 {
            return input;
        }
        chunk = chunk.div_ceil(2);
    }
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Runs a target's cases; on a failure, cuts the input down, saves it and fails with where it is.
fn fuzz(name: &str) {
    let t = target(name);
    let seeds = (t.seeds)();
    assert!(!seeds.is_empty(), "{name}: no seed files");
    for s in &seeds {
        if let Err(p) = run_case(t, s) {
            panic!("fuzz {name}: a shipped seed file fails: {p}");
        }
    }
    let mut runner = TestRunner::new(config(t.cases));
    let strategy = with_flags(t, seeds.len());
    let result = runner.run(&strategy, |(input, flags)| {
        let mut bytes: Vec<u8> = flags.concat().into_bytes();
        bytes.extend(input.bytes(t, &seeds));
        match run_case(t, &bytes) {
            Ok(_) => Ok(()),
            Err(p) => Err(TestCaseError::fail(p.to_string())),
        }
    });
    let (input, flags) = match result {
        Ok(()) => return,
        Err(TestError::Fail(_, value)) => value,
        Err(TestError::Abort(why)) => panic!("fuzz {name}: proptest gave up: {why}"),
    };
    let mut bytes: Vec<u8> = flags.concat().into_bytes();
    bytes.extend(input.bytes(t, &seeds));
    let Err(problem) = run_case(t, &bytes) else {
        panic!("fuzz {name}: a failure did not reproduce (flaky?): {input:?}")
    };
    let minimal = cut_down(t, bytes, &problem);
    let problem = run_case(t, &minimal).err().unwrap_or(problem);
    let dir = tmp().join("fuzz-found").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{:016x}", fnv(&minimal)));
    std::fs::write(&path, &minimal).unwrap();
    panic!(
        "fuzz {name}: {problem}\n  minimal input ({} bytes): {:?}\n  saved as {}\n  \
         copy it to tests/fixtures/fuzz/{name}/NAME to keep it as a regression case",
        minimal.len(),
        String::from_utf8_lossy(&minimal[..minimal.len().min(2000)]),
        path.display()
    );
}

#[test]
fn fuzz_tree_files() {
    fuzz("tree");
}

#[test]
fn fuzz_setup_files() {
    fuzz("setup");
}

#[test]
fn fuzz_urdf() {
    fuzz("urdf");
}

#[test]
fn fuzz_food_files() {
    fuzz("food");
}

#[test]
fn fuzz_dmp_files() {
    fuzz("dmp");
}

#[test]
fn fuzz_demonstration_csv() {
    fuzz("csv");
}

#[test]
fn fuzz_wav() {
    fuzz("wav");
}

#[test]
fn fuzz_plugin_records() {
    fuzz("codec");
}

// ---------------------------------------------------------------------------------------------
// The regression corpus.

/// Corpus files that still fail, with why; each has an ignored test of its own below, so that the
/// suite stays green until the loader is fixed. Remove both when it is.
const OPEN: &[(&str, &str)] = &[];

/// The corpus file of the parameter-interpolation bomb (found by this fuzzer, fixed in the tree
/// loader); while it is open the tree fuzzer does not draw such bombs, or every CI run would find it
/// again.
const PARAM_BOMB: &str = "tree/param-interpolation-bomb.ron";

fn is_open(rel: &str) -> bool {
    OPEN.iter().any(|(open, _)| *open == rel)
}

fn corpus() -> Vec<(String, PathBuf)> {
    let root = repo().join("tests/fixtures/fuzz");
    let mut out = Vec::new();
    for t in TARGETS {
        let Ok(dir) = std::fs::read_dir(root.join(t.name)) else {
            continue;
        };
        for entry in dir {
            let path = entry.unwrap().path();
            if path.is_file() {
                let rel = format!("{}/{}", t.name, path.file_name().unwrap().to_string_lossy());
                out.push((rel, path));
            }
        }
    }
    out.sort();
    out
}

/// Runs one corpus file: no panic, hang or unbounded allocation, and a refusal with a message (a
/// file whose name starts with `ok-` may also load).
fn regression(rel: &str) -> Result<(), String> {
    let path = repo().join("tests/fixtures/fuzz").join(rel);
    let loader = rel.split('/').next().unwrap_or_default();
    let t = target(loader);
    let bytes = std::fs::read(&path).map_err(|e| format!("{rel}: {e}"))?;
    match run_case(t, &bytes) {
        Err(p) => Err(format!("{rel}: {p}")),
        Ok(Outcome::Loaded) if !rel.contains("/ok-") => {
            Err(format!("{rel}: loaded, but the corpus expects a refusal"))
        }
        Ok(_) => Ok(()),
    }
}

#[test]
fn fuzz_regressions() {
    let corpus = corpus();
    let failures: Vec<String> = corpus
        .iter()
        .filter(|(rel, _)| !is_open(rel))
        .filter_map(|(rel, _)| regression(rel).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} corpus files fail:\n{}",
        failures.len(),
        corpus.len(),
        failures.join("\n")
    );
    for (open, _) in OPEN {
        assert!(
            corpus.iter().any(|(rel, _)| rel == open),
            "{open} is listed as open but is not in tests/fixtures/fuzz/"
        );
    }
}
