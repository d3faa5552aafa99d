//! Labels as the paper made them (§IV-A): each window takes the class its protocol's executing skill
//! implies, and each boundary where the knife comes into or out of contact is moved from the
//! moment the skill switched (when the robot *noticed*) onto the event in the force, found by online
//! Bayesian changepoint detection and force-gradient thresholding. Nothing here reads the
//! simulator's truth: it is the procedure a user runs on a robot's recordings. [`agreement`] then
//! compares the result with the truth where there is one.
//!
//! # The skill context
//!
//! | protocol | skill | class |
//! |---|---|---|
//! | any | `move_until_contact` down onto the board (board protocols, the localisation's first move) | in air, then hitting the board at the contact |
//! | food protocols | `move_until_contact` (down onto the food, or along x onto its free end) | in air, then hitting the food |
//! | board protocols | `hold` after a contact, a scrape's `move_to` pressing onto the board | hitting the board |
//! | food protocols | `hold` after a contact, a scrape's `move_to` pressing onto the food | hitting the food |
//! | scrapes | `move_relative` in contact | scraping the board / the food |
//! | slicing | `slice_dmp`, `press` | slicing the food, then hitting the board from the strike that ends the slice |
//! | any | `lift`, `move_to` out of contact, `slice_dmp` in the air, everything else | in air |
//!
//! A skill that starts in contact (a `lift` after a hit) keeps the contact's class until the force
//! says the knife came off; a `move_until_contact` that ends in contact switches at the force's
//! onset. Each window's label is the class that covers most of it, as the truth's is.

use crate::window::WindowRow;
use sous_api::ContactState;
use sous_changepoint::gradient::{self, GradientParams};
use sous_changepoint::{Bocpd, ChangepointOptions, ConstantHazard, NormalGamma, changepoints};
use sous_features::layout::{AUDIO_LEN, WRENCH_AXES, WRENCH_SAMPLES};
use std::collections::BTreeMap;

/// Where a dataset's `label` column comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelSource {
    /// The paper's procedure: skill context refined by changepoints and the force gradient.
    Paper,
    /// The simulator's true contact state (only where asked: a robot has none).
    Truth,
}

impl LabelSource {
    /// `paper` or `truth`.
    pub fn name(self) -> &'static str {
        match self {
            LabelSource::Paper => "paper",
            LabelSource::Truth => "truth",
        }
    }
}

impl std::str::FromStr for LabelSource {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(LabelSource::Paper),
            "truth" => Ok(LabelSource::Truth),
            _ => Err(format!("`{s}`: the labels are `paper` or `truth`")),
        }
    }
}

/// The force-signal rate the labeller works at: the wrench samples of the features (Hz).
const RATE: f64 = crate::episode::WRENCH_RATE_HZ;
/// How far (s) a boundary may move from where the skill switched onto a detected event.
const SEARCH_S: f64 = 0.25;

/// Fills the `label` of one episode's rows (in window order) from `source`. Rows without truth keep
/// an empty label under [`LabelSource::Truth`].
pub fn label_episode(rows: &mut [WindowRow], source: LabelSource) {
    match source {
        LabelSource::Truth => {
            for r in rows.iter_mut() {
                r.label = r.truth.clone();
            }
        }
        LabelSource::Paper => {
            let timeline = paper_timeline(rows);
            for r in rows.iter_mut() {
                r.label = timeline.majority(r.t_start, r.t_end).name().to_string();
            }
        }
    }
}

/// Per-class agreement of labels with the truth: a confusion matrix over the rows that have both.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Agreement {
    /// `counts[truth][label]`, in [`ContactState::ALL`] order.
    pub counts: [[usize; 6]; 6],
}

impl Agreement {
    /// Adds rows.
    pub fn add(&mut self, rows: &[WindowRow]) {
        for r in rows {
            if let (Some(t), Some(l)) = (class_index(&r.truth), class_index(&r.label)) {
                self.counts[t][l] += 1;
            }
        }
    }

    /// Rows compared.
    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Fraction of rows whose label is their truth.
    pub fn accuracy(&self) -> f64 {
        let right: usize = (0..6).map(|i| self.counts[i][i]).sum();
        right as f64 / self.total().max(1) as f64
    }

    /// Per class: (truth rows, recall = labelled as it, precision = labelled it and truly it).
    pub fn per_class(&self) -> Vec<(ContactState, usize, f64, f64)> {
        (0..6)
            .map(|i| {
                let truth: usize = self.counts[i].iter().sum();
                let labelled: usize = (0..6).map(|t| self.counts[t][i]).sum();
                let hit = self.counts[i][i];
                (
                    ContactState::ALL[i],
                    truth,
                    hit as f64 / truth.max(1) as f64,
                    hit as f64 / labelled.max(1) as f64,
                )
            })
            .collect()
    }
}

fn class_index(name: &str) -> Option<usize> {
    ContactState::ALL.iter().position(|c| c.name() == name)
}

/// A piecewise-constant class over time: `(from, class)` in time order.
#[derive(Debug, Clone, Default)]
struct Timeline {
    pieces: Vec<(f64, ContactState)>,
}

impl Timeline {
    fn at(&self, t: f64) -> ContactState {
        match self.pieces.partition_point(|(from, _)| *from <= t) {
            0 => self.pieces.first().map_or(ContactState::InAir, |p| p.1),
            i => self.pieces[i - 1].1,
        }
    }

    /// The class covering most of `(t0, t1]`, sampled at the force rate's resolution.
    fn majority(&self, t0: f64, t1: f64) -> ContactState {
        let n = (((t1 - t0) * 1000.0).round() as usize).max(1);
        let mut counts = [0usize; 6];
        for k in 0..n {
            let t = t0 + (k as f64 + 0.5) * (t1 - t0) / n as f64;
            let c = self.at(t);
            if let Some(i) = ContactState::ALL.iter().position(|x| *x == c) {
                counts[i] += 1;
            }
        }
        let best = (0..6)
            .max_by(|&a, &b| counts[a].cmp(&counts[b]).then(b.cmp(&a)))
            .unwrap_or(0);
        ContactState::ALL[best]
    }
}

/// One execution of a skill: its node kind and when it ran.
#[derive(Debug, Clone)]
struct Segment {
    skill: String,
    start: f64,
    end: f64,
}

/// The knife's force magnitude at 100 Hz, rebuilt from the rows' wrench features (each row holds
/// the ten latest samples, oldest first), with its time grid.
fn force_series(rows: &[WindowRow]) -> (f64, Vec<f64>) {
    let mut samples: BTreeMap<i64, f64> = BTreeMap::new();
    for r in rows {
        if r.features.len() < AUDIO_LEN + WRENCH_SAMPLES * WRENCH_AXES {
            continue;
        }
        for s in 0..WRENCH_SAMPLES {
            let base = AUDIO_LEN + s * WRENCH_AXES;
            let f = &r.features[base..base + 3];
            let norm = f
                .iter()
                .map(|v| f64::from(*v) * f64::from(*v))
                .sum::<f64>()
                .sqrt();
            let t = r.t_end - (WRENCH_SAMPLES - 1 - s) as f64 / RATE;
            samples.insert((t * RATE).round() as i64, norm);
        }
    }
    let Some((&first, _)) = samples.iter().next() else {
        return (0.0, Vec::new());
    };
    let last = samples.keys().next_back().copied().unwrap_or(first);
    let mut out = Vec::with_capacity((last - first + 1) as usize);
    let mut held = 0.0;
    for k in first..=last {
        if let Some(v) = samples.get(&k) {
            held = *v;
        }
        out.push(held);
    }
    (first as f64 / RATE, out)
}

/// Times (s) of the force events: changepoints of the force (standardised by its noise) and
/// gradient onsets of its rises and falls.
fn force_events(t0: f64, force: &[f64]) -> Vec<f64> {
    if force.len() < 8 {
        return Vec::new();
    }
    // Noise from the median absolute first difference, so that contact steps do not inflate it.
    let mut diffs: Vec<f64> = force.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    diffs.sort_by(f64::total_cmp);
    let sigma = (diffs[diffs.len() / 2] / 0.6745 / std::f64::consts::SQRT_2).max(0.02);
    let z: Vec<f64> = force.iter().map(|v| v / sigma).collect();
    let mut events = Vec::new();
    let prior = NormalGamma {
        mu0: 0.0,
        kappa0: 0.01,
        alpha0: 1.0,
        beta0: 1.0,
    };
    if let Ok(model) = Bocpd::new(prior, ConstantHazard { lambda: 100.0 })
        && let Ok(mut model) = model.with_max_run_length(300)
        && let Ok(found) = changepoints(
            &mut model,
            &z,
            &ChangepointOptions {
                min_drop: 5,
                min_probability: 0.5,
            },
        )
    {
        events.extend(found.into_iter().map(|c| c.start));
    }
    let params = GradientParams {
        sample_rate: RATE,
        slope: 20.0 * sigma * RATE / 10.0,
        window: 0.03,
        min_level: 0.0,
    };
    let baseline = force.iter().copied().fold(f64::INFINITY, f64::min);
    let rising: Vec<f64> = force.iter().map(|v| v - baseline).collect();
    let falling: Vec<f64> = force.iter().map(|v| -v).collect();
    for signal in [&rising, &falling] {
        if let Ok(found) = gradient::onsets(signal, &GradientParams {
            min_level: f64::NEG_INFINITY,
            ..params
        }) {
            // An onset is reported at the end of the fitted window's first steep stretch; the
            // event began about a window earlier.
            let w = (params.window * RATE).round() as usize;
            events.extend(found.into_iter().map(|i| i.saturating_sub(w / 2)));
        }
    }
    let mut times: Vec<f64> = events.into_iter().map(|i| t0 + i as f64 / RATE).collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 0.5 / RATE);
    times
}

/// The skill executions of an episode, from its rows.
fn segments(rows: &[WindowRow]) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for r in rows {
        let start = r.t_end - r.skill_t;
        match out.last_mut() {
            Some(s) if s.skill == r.skill && (s.start - start).abs() < 1e-6 => s.end = r.t_end,
            _ => out.push(Segment {
                skill: r.skill.clone(),
                start: if r.skill.is_empty() { r.t_start } else { start },
                end: r.t_end,
            }),
        }
    }
    out
}

/// The class a skill implies in a protocol, and whether it is a contact the skill begins in, ends
/// in, or holds throughout.
fn context_class(protocol: &str, skill: &str, previous: ContactState) -> ContactState {
    let on_board = matches!(protocol, "board_hits" | "board_scrapes" | "air_slicing");
    let hit = if on_board {
        ContactState::HittingBoard
    } else {
        ContactState::HittingObject
    };
    match skill {
        "hold" if previous != ContactState::InAir => previous,
        // The press onto the surface before a scrape; elsewhere a move_to after a contact (the
        // localisation's back-off, the move up to clearance) leaves it.
        "move_to" if previous != ContactState::InAir && protocol.ends_with("scrapes") => previous,
        "move_relative" if previous != ContactState::InAir => {
            if on_board {
                ContactState::ScrapingBoard
            } else {
                ContactState::ScrapingObject
            }
        }
        "slice_dmp" | "press" if protocol == "slicing" => ContactState::SlicingObject,
        "move_until_contact" => hit,
        _ => ContactState::InAir,
    }
}

/// The paper's labels of one episode as a timeline.
fn paper_timeline(rows: &[WindowRow]) -> Timeline {
    let Some(first) = rows.first() else {
        return Timeline::default();
    };
    let protocol = first.protocol.as_str();
    let (t0, force) = force_series(rows);
    let events = force_events(t0, &force);
    let nearest = |t: f64, before: f64, after: f64| -> Option<f64> {
        events
            .iter()
            .copied()
            .filter(|e| *e >= t - before && *e <= t + after)
            .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
    };
    let segs = segments(rows);
    let mut pieces: Vec<(f64, ContactState)> = Vec::new();
    let mut state = ContactState::InAir;
    for (i, seg) in segs.iter().enumerate() {
        let class = context_class(protocol, &seg.skill, state);
        let next_skill = segs.get(i + 1).map(|s| s.skill.as_str()).unwrap_or("");
        match seg.skill.as_str() {
            // In the air until the contact that ends the move: the board under the knife on the
            // localisation's first move and on the board protocols, the food otherwise.
            "move_until_contact" => {
                pieces.push((seg.start, ContactState::InAir));
                let ends_in_contact = !next_skill.is_empty();
                if ends_in_contact {
                    let hit = if protocol == "slicing" || !is_board_move(&segs, i, protocol) {
                        class
                    } else {
                        ContactState::HittingBoard
                    };
                    let onset = nearest(seg.end, SEARCH_S, 0.02).unwrap_or(seg.end);
                    pieces.push((onset, hit));
                    state = hit;
                } else {
                    state = ContactState::InAir;
                }
            }
            "slice_dmp" if protocol == "slicing" => {
                pieces.push((seg.start, ContactState::SlicingObject));
                // The strike on the board that ends the slice: the force event nearest its end.
                let strike = nearest(seg.end, SEARCH_S, 0.0).unwrap_or(seg.end);
                pieces.push((strike, ContactState::HittingBoard));
                state = ContactState::HittingBoard;
            }
            _ => {
                if state != ContactState::InAir && class == ContactState::InAir {
                    // The skill starts in contact and leaves it: the force says when.
                    let off = nearest(seg.start, 0.02, SEARCH_S).unwrap_or(seg.start);
                    pieces.push((seg.start, state));
                    pieces.push((off, ContactState::InAir));
                } else {
                    pieces.push((seg.start, class));
                }
                state = class;
            }
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    Timeline { pieces }
}

/// Whether the `move_until_contact` at `i` comes down onto the board rather than the food: on the
/// board protocols always; on the food protocols only the localisation's first move, the one
/// before any other contact move.
fn is_board_move(segs: &[Segment], i: usize, protocol: &str) -> bool {
    if matches!(protocol, "board_hits" | "board_scrapes" | "air_slicing") {
        return true;
    }
    !segs[..i].iter().any(|s| s.skill == "move_until_contact")
}
