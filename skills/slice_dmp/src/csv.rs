//! Trajectories as CSV: a header `t,x,y,z`, then one sample per line (seconds, metres, knife frame).
//!
//! Reading is strict, because a demonstration that is silently misread produces a DMP that moves the
//! knife wrongly: the header must be exactly `t,x,y,z` (spaces around names are allowed), every line has
//! four finite numbers (positions within 10 m), `t` increases strictly over 0.05 to 60 s, and there are
//! [`MIN_SAMPLES`] to [`MAX_SAMPLES`] samples. Blank lines are skipped. Every refusal names the file
//! and line.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Error;

/// The columns of a trajectory CSV, in order.
pub const COLUMNS: [&str; 4] = ["t", "x", "y", "z"];

/// The fewest samples a demonstration may have: enough for second differences and for the regression
/// to see a stroke rather than a point.
pub const MIN_SAMPLES: usize = 10;

/// The most samples a demonstration may have: 100 s at 1 kHz (the fit's cost grows with them).
pub const MAX_SAMPLES: usize = 100_000;

/// A Cartesian trajectory of the knife: times and positions, as columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Times, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// X (lateral, along the blade's back-and-forth motion), metres.
    pub x: Vec<f64>,
    /// Y (across the blade), metres.
    pub y: Vec<f64>,
    /// Z (vertical, up), metres.
    pub z: Vec<f64>,
}

impl Trajectory {
    /// An empty trajectory with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t: Vec::with_capacity(n),
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, t: f64, x: f64, y: f64, z: f64) {
        self.t.push(t);
        self.x.push(x);
        self.y.push(y);
        self.z.push(z);
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Checks what a demonstration needs: equal column lengths, finite values, strictly increasing time,
    /// at least [`MIN_SAMPLES`] samples.
    pub fn validate(&self) -> Result<(), Error> {
        let n = self.t.len();
        if self.x.len() != n || self.y.len() != n || self.z.len() != n {
            return Err(Error::Invalid("columns differ in length".into()));
        }
        if n < MIN_SAMPLES {
            return Err(Error::Invalid(format!(
                "{n} samples; a demonstration needs at least {MIN_SAMPLES}"
            )));
        }
        for k in 0..n {
            for (name, v) in [
                ("t", self.t[k]),
                ("x", self.x[k]),
                ("y", self.y[k]),
                ("z", self.z[k]),
            ] {
                if !v.is_finite() {
                    return Err(Error::Invalid(format!(
                        "sample {k}: {name} is not finite ({v})"
                    )));
                }
            }
            if k > 0 && self.t[k] <= self.t[k - 1] {
                return Err(Error::Invalid(format!(
                    "sample {k}: t = {} does not increase (previous {})",
                    self.t[k],
                    self.t[k - 1]
                )));
            }
        }
        Ok(())
    }

    /// Parses CSV text; `path` only names the source in errors.
    pub fn from_csv_str(text: &str, path: &str) -> Result<Self, Error> {
        let err = |line: usize, message: String| Error::Csv {
            path: path.to_string(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty());
        let Some((hline, header)) = lines.next() else {
            return Err(err(
                1,
                "empty file; expected a header line `t,x,y,z`".into(),
            ));
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names != COLUMNS {
            let message = if names.iter().all(|n| n.parse::<f64>().is_ok()) {
                format!(
                    "missing header: expected `t,x,y,z` as the first line, found data `{header}`"
                )
            } else {
                format!("wrong columns: expected the header `t,x,y,z`, found `{header}`")
            };
            return Err(err(hline, message));
        }
        let mut traj = Trajectory::default();
        let mut last_line = hline;
        for (line, text) in lines {
            last_line = line;
            let fields: Vec<&str> = text.split(',').map(str::trim).collect();
            if fields.len() != COLUMNS.len() {
                return Err(err(
                    line,
                    format!("expected 4 columns (t,x,y,z), found {}", fields.len()),
                ));
            }
            let mut v = [0.0; 4];
            for ((slot, field), name) in v.iter_mut().zip(&fields).zip(COLUMNS) {
                let value: f64 = field
                    .parse()
                    .map_err(|_| err(line, format!("column {name}: `{field}` is not a number")))?;
                if !value.is_finite() {
                    return Err(err(
                        line,
                        format!("column {name}: `{field}` is not a finite number"),
                    ));
                }
                let max = crate::dmp::limits::MAX_START;
                if name != "t" && value.abs() > max {
                    return Err(err(
                        line,
                        format!(
                            "column {name}: {value} m is farther than {max} m from the knife frame's origin"
                        ),
                    ));
                }
                *slot = value;
            }
            if let Some(&prev) = traj.t.last()
                && v[0] <= prev
            {
                return Err(err(
                    line,
                    format!(
                        "t = {} does not increase (the previous sample is at t = {prev})",
                        v[0]
                    ),
                ));
            }
            if traj.len() >= MAX_SAMPLES {
                return Err(err(
                    line,
                    format!("more than {MAX_SAMPLES} samples; a demonstration is one stroke"),
                ));
            }
            traj.push(v[0], v[1], v[2], v[3]);
        }
        let (lo, hi) = crate::dmp::limits::DURATION;
        if let (Some(first), Some(last)) = (traj.t.first(), traj.t.last())
            && traj.len() >= MIN_SAMPLES
            && !(last - first >= lo && last - first <= hi)
        {
            return Err(err(
                last_line,
                format!(
                    "the demonstration lasts {} s; a stroke lasts {lo} to {hi} s",
                    last - first
                ),
            ));
        }
        if traj.len() < MIN_SAMPLES {
            return Err(err(
                last_line,
                format!(
                    "too few samples: {} (a demonstration needs at least {MIN_SAMPLES})",
                    traj.len()
                ),
            ));
        }
        Ok(traj)
    }

    /// Reads a CSV file.
    pub fn read_csv(path: &Path) -> Result<Self, Error> {
        let text = sous_api::input::read_text(path).map_err(|e| Error::io(path, e))?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// The CSV text: the header, then times to the microsecond and positions to 0.1 µm.
    pub fn to_csv_string(&self) -> String {
        let mut s = String::with_capacity(48 * (self.len() + 1));
        s.push_str("t,x,y,z\n");
        for k in 0..self.len() {
            // Writing into a String cannot fail.
            let _ = writeln!(
                s,
                "{:.6},{:.7},{:.7},{:.7}",
                self.t[k], self.x[k], self.y[k], self.z[k]
            );
        }
        s
    }

    /// Writes a CSV file.
    pub fn write_csv(&self, path: &Path) -> Result<(), Error> {
        std::fs::write(path, self.to_csv_string()).map_err(|e| Error::io(path, e))
    }
}
