//! Sharding a search across machines: shard K of N runs the units whose index is K − 1 modulo N and
//! writes their results to a file; [`merge`] checks that a set of files is exactly the N shards of
//! one search and returns all results, from which [`crate::answer`] gives the same answer as one
//! machine (the answer depends on the units' results only, and a unit's result depends only on
//! the spec and the unit).

use crate::error::{MergeError, ShardError};
use crate::search::{SearchSpec, Unit, UnitResult};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The format of shard files; a merge refuses any other.
pub const FORMAT: &str = "sous-tune-shard/1";

/// The most shards a search may be split into.
pub const MAX_SHARDS: u32 = 100_000;

/// Shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, 1 to `count`.
    pub index: u32,
    /// How many shards.
    pub count: u32,
}

impl Shard {
    /// The whole search on one machine.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether this shard runs the unit with index `unit`: round-robin, so that the restarts of one
    /// food spread over shards.
    pub fn takes(&self, unit: usize) -> bool {
        unit % self.count as usize == (self.index - 1) as usize
    }

    /// The units of `spec` this shard runs.
    pub fn units(&self, spec: &SearchSpec) -> Vec<Unit> {
        spec.units()
            .into_iter()
            .filter(|u| self.takes(u.index))
            .collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    /// `K/N`: shard K (1 to N) of N (1 to [`MAX_SHARDS`]); the index of a Slurm array task run
    /// with `--array=1-N`, or a Kubernetes indexed job's `JOB_COMPLETION_INDEX + 1`.
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax(s.to_string());
        let (k, n) = s.trim().split_once('/').ok_or_else(syntax)?;
        let k: u64 = k.trim().parse().map_err(|_| syntax())?;
        let n: u64 = n.trim().parse().map_err(|_| syntax())?;
        let range = |why: String| ShardError::Range {
            given: s.to_string(),
            why,
        };
        if n == 0 || n > u64::from(MAX_SHARDS) {
            return Err(range(format!(
                "the shard count must be within 1..={MAX_SHARDS}"
            )));
        }
        if k == 0 || k > n {
            return Err(range(format!(
                "the shard index must be within 1..={n} (shards count from 1)"
            )));
        }
        Ok(Shard {
            index: k as u32,
            count: n as u32,
        })
    }
}

/// What a shard writes: the search, which shard it is, and its units' results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    /// [`FORMAT`].
    pub format: String,
    /// Which shard.
    pub shard: Shard,
    /// The search.
    pub spec: SearchSpec,
    /// The results of the shard's units, in unit order.
    pub units: Vec<UnitResult>,
}

impl ShardFile {
    /// The file of `shard` of `spec` with `units`' results.
    pub fn new(spec: SearchSpec, shard: Shard, units: Vec<UnitResult>) -> ShardFile {
        ShardFile {
            format: FORMAT.to_string(),
            shard,
            spec,
            units,
        }
    }

    /// Reads a shard file (capped like every input of sous: a device or a huge file is refused).
    pub fn read(path: &Path) -> Result<ShardFile, MergeError> {
        let text = sous_api::input::read_text(path).map_err(|e| MergeError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let parse = |message: String| MergeError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| parse(e.to_string()))?;
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(FORMAT) {
            return Err(parse(format!(
                "its format is {}, expected {FORMAT:?}",
                format.map_or("missing".to_string(), |f| format!("{f:?}"))
            )));
        }
        serde_json::from_value(value).map_err(|e| parse(e.to_string()))
    }

    /// The file as JSON text.
    pub fn to_json(&self) -> String {
        // Serializing plain data cannot fail; an empty object would be refused by `read`.
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into())
    }
}

/// Checks that `files` are the shards of one search, each once, every one present, each holding the
/// results of its own units; returns the search and all results in unit order.
pub fn merge(files: &[(PathBuf, ShardFile)]) -> Result<(SearchSpec, Vec<UnitResult>), MergeError> {
    let Some((first_path, first)) = files.first() else {
        return Err(MergeError::NoFiles);
    };
    let count = first.shard.count;
    let mut holder: Vec<Option<&PathBuf>> = vec![None; count as usize];
    let reference = serde_json::to_value(&first.spec).unwrap_or_default();
    for (path, f) in files {
        if f.spec != first.spec {
            let theirs = serde_json::to_value(&f.spec).unwrap_or_default();
            return Err(MergeError::Foreign {
                path: path.clone(),
                first: first_path.clone(),
                field: first_difference(&reference, &theirs),
            });
        }
        if f.shard.count != count || f.shard.index == 0 || f.shard.index > count {
            return Err(MergeError::Count {
                path: path.clone(),
                index: f.shard.index,
                count: f.shard.count,
                expected: count,
            });
        }
        let slot = &mut holder[(f.shard.index - 1) as usize];
        if let Some(other) = slot {
            return Err(MergeError::Duplicate {
                index: f.shard.index,
                first: (*other).clone(),
                second: path.clone(),
            });
        }
        *slot = Some(path);
        check_shape(path, f)?;
        check_units(path, f)?;
    }
    let missing: Vec<u32> = (1..=count)
        .filter(|i| holder[(*i - 1) as usize].is_none())
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing { missing, count });
    }
    let units = first.spec.units();
    let mut results: Vec<(usize, UnitResult)> = Vec::new();
    for (_, f) in files {
        let mine = f.shard.units(&f.spec);
        results.extend(mine.iter().map(|u| u.index).zip(f.units.iter().cloned()));
    }
    results.sort_by_key(|(i, _)| *i);
    debug_assert_eq!(results.len(), units.len());
    Ok((
        first.spec.clone(),
        results.into_iter().map(|(_, r)| r).collect(),
    ))
}

/// Every point of a file has one finite value per searched parameter: a file edited by hand (or
/// cut short) is refused here rather than misread later.
fn check_shape(path: &Path, f: &ShardFile) -> Result<(), MergeError> {
    let n = f.spec.dims.len();
    let bad = |why: String| MergeError::Shape {
        path: path.to_path_buf(),
        why,
    };
    let fits = |x: &[f64]| x.len() == n && x.iter().all(|v| v.is_finite());
    if n == 0 {
        return Err(bad("it searches no parameter".into()));
    }
    if let Some(food) = f.spec.foods.iter().find(|food| !fits(&food.start)) {
        return Err(bad(format!(
            "the start of {} is not {n} numbers",
            food.name
        )));
    }
    if f.spec.starts.iter().any(|x| !fits(x)) {
        return Err(bad(format!("a restart's start is not {n} numbers")));
    }
    for r in &f.units {
        let points = [&r.baseline, &r.best, &r.lowest];
        if points.into_iter().flatten().any(|e| !fits(&e.x)) {
            return Err(bad(format!(
                "a point of {} restart {} is not {n} numbers",
                r.food, r.restart
            )));
        }
    }
    Ok(())
}

/// A shard's results must be its units', in order.
fn check_units(path: &Path, f: &ShardFile) -> Result<(), MergeError> {
    let expected = f.shard.units(&f.spec);
    let why = if expected.len() != f.units.len() {
        Some(format!(
            "{} results where the shard has {} units",
            f.units.len(),
            expected.len()
        ))
    } else {
        expected
            .iter()
            .zip(&f.units)
            .find(|(u, r)| u.food != r.food || u.restart != r.restart)
            .map(|(u, r)| {
                format!(
                    "{} restart {} where {} restart {} belongs",
                    r.food, r.restart, u.food, u.restart
                )
            })
    };
    match why {
        Some(why) => Err(MergeError::Units {
            path: path.to_path_buf(),
            index: f.shard.index,
            count: f.shard.count,
            why,
        }),
        None => Ok(()),
    }
}

/// The path of the first field where two JSON values differ (`seeds`, `foods[0].start`).
fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> String {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in x {
                match y.get(k) {
                    Some(w) if w == v => {}
                    Some(w) => {
                        let inner = first_difference(v, w);
                        return if inner.is_empty() {
                            k.clone()
                        } else if inner.starts_with('[') {
                            format!("{k}{inner}")
                        } else {
                            format!("{k}.{inner}")
                        };
                    }
                    None => return k.clone(),
                }
            }
            y.keys()
                .find(|k| !x.contains_key(*k))
                .cloned()
                .unwrap_or_default()
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .position(|(v, w)| v != w)
            .map(|i| {
                let inner = first_difference(&x[i], &y[i]);
                if inner.is_empty() || inner.starts_with('[') {
                    format!("[{i}]{inner}")
                } else {
                    format!("[{i}].{inner}")
                }
            })
            .unwrap_or_default(),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::tests::{fake, spec};
    use crate::search::{answer, run_units};

    #[test]
    fn shard_syntax_and_ranges() {
        assert_eq!("2/3".parse(), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/2", "3/2", "1/0", "1", "a/b", "-1/2", "1/2/3", "1/100001"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        assert_eq!(
            "0/2".parse::<Shard>().unwrap_err().to_string(),
            "`0/2`: the shard index must be within 1..=2 (shards count from 1)"
        );
    }

    fn shard_files(n: u32) -> Vec<(PathBuf, ShardFile)> {
        let s = spec(3);
        (1..=n)
            .map(|k| {
                let shard = Shard { index: k, count: n };
                let units = run_units(&s, &shard.units(&s), &fake, &|| ()).unwrap();
                (
                    PathBuf::from(format!("shard-{k}.json")),
                    ShardFile::new(s.clone(), shard, units),
                )
            })
            .collect()
    }

    #[test]
    fn merged_shards_give_the_answer_of_one_machine() {
        let s = spec(3);
        let whole = answer(&s, &run_units(&s, &s.units(), &fake, &|| ()).unwrap());
        for n in [2, 4, 7] {
            let mut files = shard_files(n);
            files.reverse();
            let (merged_spec, results) = merge(&files).unwrap();
            assert_eq!(answer(&merged_spec, &results), whole, "{n} shards");
        }
    }

    #[test]
    fn missing_duplicate_foreign_and_tampered_shards_are_refused() {
        let files = shard_files(3);
        let e = merge(&files[..2]).unwrap_err();
        assert_eq!(e.to_string(), "missing shard 3 of 3");
        let mut dup = files.clone();
        dup[2] = (PathBuf::from("again.json"), files[1].1.clone());
        assert!(matches!(
            merge(&dup).unwrap_err(),
            MergeError::Duplicate { index: 2, .. }
        ));
        let mut foreign = files.clone();
        foreign[1].1.spec.seeds = vec![1, 3];
        let e = merge(&foreign).unwrap_err();
        assert!(
            matches!(&e, MergeError::Foreign { field, .. } if field == "seeds[1]"),
            "{e}"
        );
        let mut other = files.clone();
        other[1].1.spec.foods[0].start[1] = 2.0;
        let e = merge(&other).unwrap_err();
        assert!(e.to_string().contains("`foods[0].start[1]` differs"), "{e}");
        let mut tampered = files.clone();
        tampered[0].1.units.swap(0, 1);
        assert!(matches!(
            merge(&tampered).unwrap_err(),
            MergeError::Units { index: 1, .. }
        ));
        let mut cut = files.clone();
        cut[1].1.units[0].best.as_mut().unwrap().x.pop();
        let e = merge(&cut).unwrap_err();
        assert!(matches!(e, MergeError::Shape { .. }), "{e}");
        let mut recount = files;
        recount[2].1.shard.count = 4;
        assert!(matches!(
            merge(&recount).unwrap_err(),
            MergeError::Count { .. }
        ));
    }

    #[test]
    fn shard_files_round_trip_and_other_formats_are_refused() {
        let files = shard_files(2);
        let dir = std::env::temp_dir().join(format!("sous-tune-shard-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.json");
        std::fs::write(&p, files[0].1.to_json()).unwrap();
        assert_eq!(ShardFile::read(&p).unwrap(), files[0].1);
        std::fs::write(&p, r#"{"format": "other/1"}"#).unwrap();
        let e = ShardFile::read(&p).unwrap_err();
        assert!(e.to_string().contains("its format is \"other/1\""), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
