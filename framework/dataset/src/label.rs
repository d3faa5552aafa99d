//! Labels as the paper made them (§IV-A): each window takes the class its protocol's executing skill
//! implies, and each boundary where the knife comes into or out of contact is moved from the
//! moment the skill switched (when the robot *noticed*) onto the event in the force, found by online
//! Bayesian changepoint detection and force-gradient thresholding. Nothing here reads the
//! simulator's truth: it is the procedure a user runs on a robot's recordings. [`Agreement`] then
//! compares the result with the truth where there is one.
//!
//! # The skill context
//!
//! | protocol | skill | class |
//! |---|---|---|
//! | board protocols, and a food protocol's first `move_until_contact` (the localisation, down onto the board) | `move_until_contact` | in air, then hitting the board from the force event nearest the contact |
//! | food protocols | the other `move_until_contact`s (along x onto the free end, down onto the food) | in air, then hitting the food from the event |
//! | hits and scrapes | `hold`, and the first `move_to` after the protocol's own contact (resting or pressing on the surface) | the contact's class |
//! | scrapes | the `move_to`s after it (sliding with the target below the surface) | scraping the board / the food |
//! | slicing | `slice_dmp`, `press` | slicing the food; from the last steep fall of the force before the strike, in the air; from the strike that ends the slice, hitting the board |
//! | any | a `lift`, any other `move_to` after a contact (the localisation's back-off, the move up after a slice) | the contact's class until the force event after it starts, then in air |
//! | any | everything else (`slice_dmp` in the air, waiting for the tongs) | in air |
//!
//! A `move_until_contact` that ends with no next skill found nothing. Each window's label is the
//! class that covers most of it, as the truth's is.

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

/// The knife's force at 100 Hz along world x, y and z, rebuilt from the rows' wrench features (each
/// row holds the ten latest samples, oldest first), with the time of its first sample. A gap (a
/// hop longer than the window) holds the last sample.
fn force_series(rows: &[WindowRow]) -> (f64, [Vec<f64>; 3]) {
    let mut samples: BTreeMap<i64, [f64; 3]> = BTreeMap::new();
    for r in rows {
        if r.features.len() < AUDIO_LEN + WRENCH_SAMPLES * WRENCH_AXES {
            continue;
        }
        for s in 0..WRENCH_SAMPLES {
            let base = AUDIO_LEN + s * WRENCH_AXES;
            let f = &r.features[base..base + 3];
            let t = r.t_end - (WRENCH_SAMPLES - 1 - s) as f64 / RATE;
            samples.insert(
                (t * RATE).round() as i64,
                [f64::from(f[0]), f64::from(f[1]), f64::from(f[2])],
            );
        }
    }
    let mut out: [Vec<f64>; 3] = Default::default();
    let Some((&first, _)) = samples.iter().next() else {
        return (0.0, out);
    };
    let last = samples.keys().next_back().copied().unwrap_or(first);
    let mut held = [0.0; 3];
    for k in first..=last {
        if let Some(v) = samples.get(&k) {
            held = *v;
        }
        for (axis, v) in out.iter_mut().zip(held) {
            axis.push(v);
        }
    }
    (first as f64 / RATE, out)
}

/// Times (s) of the force events: changepoints of the force (standardised by its noise) and
/// gradient onsets of its rises and falls.
fn force_events(t0: f64, force: &[f64]) -> (Vec<f64>, Vec<f64>) {
    if force.len() < 8 {
        return (Vec::new(), Vec::new());
    }
    let sigma = noise(force);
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
    let mut falls = Vec::new();
    for (signal, falls_too) in [(&rising, false), (&falling, true)] {
        if let Ok(found) = gradient::onsets(
            signal,
            &GradientParams {
                min_level: f64::NEG_INFINITY,
                ..params
            },
        ) {
            // An onset is reported at the end of the fitted window's first steep stretch; the
            // event began about a window earlier.
            let w = (params.window * RATE).round() as usize;
            let at: Vec<usize> = found.into_iter().map(|i| i.saturating_sub(w / 2)).collect();
            if falls_too {
                falls.extend(at.iter().map(|&i| t0 + i as f64 / RATE));
            }
            events.extend(at);
        }
    }
    let mut times: Vec<f64> = events.into_iter().map(|i| t0 + i as f64 / RATE).collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 0.5 / RATE);
    (times, falls)
}

/// The skill executions of an episode, from its rows.
fn segments(rows: &[WindowRow]) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for r in rows {
        let start = r.t_end - r.skill_t;
        match out.last_mut() {
            // Starts agree to the audio sample and the control cycle (1 ms).
            Some(s) if s.skill == r.skill && (s.start - start).abs() < 2e-3 => s.end = r.t_end,
            _ => out.push(Segment {
                skill: r.skill.clone(),
                start: if r.skill.is_empty() { r.t_start } else { start },
                end: r.t_end,
            }),
        }
    }
    out
}

/// The events found in the knife's force.
struct Force {
    events: Vec<f64>,
    /// The onsets of the knife's upward force falling steeply: a slice coming off.
    falls: Vec<f64>,
}

impl Force {
    fn of(rows: &[WindowRow]) -> Force {
        let (t0, [fx, _, fz]) = force_series(rows);
        // The contacts push the knife up (onto the board or the food) or back along x (onto the
        // food's free end): the events of both axes.
        let (mut events, falls) = force_events(t0, &fz);
        events.extend(force_events(t0, &fx).0);
        events.sort_by(f64::total_cmp);
        Force { events, falls }
    }

    /// The event nearest `t` within `[t - before, t + after]`.
    fn nearest(&self, t: f64, before: f64, after: f64) -> Option<f64> {
        self.events
            .iter()
            .copied()
            .filter(|e| *e >= t - before && *e <= t + after)
            .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
    }
}

/// The noise of a force trace: the median absolute first difference, scaled to a standard deviation,
/// so that contact steps do not inflate it.
fn noise(force: &[f64]) -> f64 {
    let mut diffs: Vec<f64> = force.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if diffs.is_empty() {
        return 0.02;
    }
    diffs.sort_by(f64::total_cmp);
    (diffs[diffs.len() / 2] / 0.6745 / std::f64::consts::SQRT_2).max(0.02)
}

/// The paper's labels of one episode as a timeline: the skills' classes, with each contact begun at
/// the force event nearest the skill switch that noticed it, and ended at the event nearest the
/// start of the skill that leaves it.
fn paper_timeline(rows: &[WindowRow]) -> Timeline {
    let Some(first) = rows.first() else {
        return Timeline::default();
    };
    let protocol = first.protocol.as_str();
    let scrapes = protocol.ends_with("scrapes");
    let force = Force::of(rows);
    let segs = segments(rows);
    let mut pieces: Vec<(f64, ContactState)> = Vec::new();
    let mut state = ContactState::InAir;
    // Whether the current contact is one the localisation made (it is left at once), and how many
    // skills have run in the protocol's own contact.
    let mut localising = false;
    let mut in_contact_skills = 0;

    for (i, seg) in segs.iter().enumerate() {
        let ends_in_contact = segs.get(i + 1).is_some_and(|s| !s.skill.is_empty());
        let leave = |pieces: &mut Vec<(f64, ContactState)>, state: ContactState| {
            pieces.push((seg.start, state));
            // The knife comes off at the force event after the skill started.
            let off = force.nearest(seg.start, 0.0, 0.1).unwrap_or(seg.start);
            pieces.push((off, ContactState::InAir));
        };
        match seg.skill.as_str() {
            // In the air until the contact that ends the move.
            "move_until_contact" => {
                pieces.push((seg.start, ContactState::InAir));
                state = ContactState::InAir;
                if ends_in_contact {
                    let board = is_board_move(&segs, i, protocol);
                    let hit = if board {
                        ContactState::HittingBoard
                    } else {
                        ContactState::HittingObject
                    };
                    let onset = force.nearest(seg.end, SEARCH_S, 0.02).unwrap_or(seg.end);
                    pieces.push((onset, hit));
                    state = hit;
                    localising = is_localisation(&segs, i, protocol);
                    in_contact_skills = 0;
                }
            }
            "slice_dmp" | "press" if protocol == "slicing" => {
                pieces.push((seg.start, ContactState::SlicingObject));
                state = ContactState::SlicingObject;
                localising = false;
                if seg.skill == "slice_dmp" && ends_in_contact {
                    // The strike on the board that ends the slice: the force event nearest its end.
                    // When the slice came off above the board, the knife fell through the air
                    // from there: the last steep fall of the force before the strike.
                    let strike = force.nearest(seg.end, SEARCH_S, 0.0).unwrap_or(seg.end);
                    if let Some(off) = force
                        .falls
                        .iter()
                        .copied()
                        .rfind(|t| *t >= strike - 0.4 && *t < strike - 0.02 && *t > seg.start)
                    {
                        pieces.push((off, ContactState::InAir));
                    }
                    pieces.push((strike, ContactState::HittingBoard));
                    state = ContactState::HittingBoard;
                }
            }
            _ if state == ContactState::InAir => pieces.push((seg.start, ContactState::InAir)),
            // The protocol's own contact: resting on the surface (a hold, the first move_to, which
            // presses onto it), then, on the scrapes, sliding along it (the move_tos after).
            "hold" | "move_to" if !localising && protocol != "slicing" => {
                let resting = seg.skill == "hold" || in_contact_skills == 0 || !scrapes;
                let class = match (resting, state) {
                    (true, s) => s,
                    (false, ContactState::HittingBoard | ContactState::ScrapingBoard) => {
                        ContactState::ScrapingBoard
                    }
                    (false, _) => ContactState::ScrapingObject,
                };
                if seg.skill == "move_to" && !scrapes && in_contact_skills > 0 {
                    leave(&mut pieces, state);
                    state = ContactState::InAir;
                } else {
                    pieces.push((seg.start, class));
                    state = class;
                    in_contact_skills += 1;
                }
            }
            // Anything else leaves the contact (a lift, the move up after a slice, the
            // localisation's back-off).
            _ => {
                leave(&mut pieces, state);
                state = ContactState::InAir;
            }
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    Timeline { pieces }
}

/// Whether the `move_until_contact` at `i` is one of the localisation's two (down onto the board,
/// then along x onto the food's free end): the first two of a food protocol.
fn is_localisation(segs: &[Segment], i: usize, protocol: &str) -> bool {
    if matches!(protocol, "board_hits" | "board_scrapes" | "air_slicing") {
        return false;
    }
    segs[..i]
        .iter()
        .filter(|s| s.skill == "move_until_contact")
        .count()
        < 2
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows every 10 ms of a board hit: moving down until 0.65 s (the skill notices the contact
    /// 70 ms after the strike at 0.58 s), resting on the board until 1.0 s, lifting off after.
    fn hit(noise: f64) -> Vec<WindowRow> {
        let force = |t: f64| {
            let wiggle = noise * ((t * 7919.0).sin() * 43758.5453).fract();
            wiggle
                + if t < 0.58 {
                    0.2
                } else if t < 1.02 {
                    2.5
                } else {
                    0.2
                }
        };
        let truth = |t: f64| {
            if (0.58..1.02).contains(&t) {
                "hitting_board"
            } else {
                "in_air"
            }
        };
        (10..=150)
            .map(|k| {
                let t_end = k as f64 / 100.0;
                let (skill, since) = if t_end <= 0.65 {
                    ("move_until_contact", 0.0)
                } else if t_end <= 1.0 {
                    ("move_to", 0.65)
                } else {
                    ("lift", 1.0)
                };
                let mut features = vec![0.0f32; WindowRow::FEATURES];
                for s in 0..WRENCH_SAMPLES {
                    let t = t_end - (WRENCH_SAMPLES - 1 - s) as f64 / RATE;
                    features[AUDIO_LEN + s * WRENCH_AXES + 2] = force(t) as f32;
                }
                // The truth of most of the window (0.05 s either side of its middle).
                let mid = t_end - 0.05;
                WindowRow {
                    episode: "board_hits/-/1".into(),
                    protocol: "board_hits".into(),
                    food: String::new(),
                    seed: 1,
                    index: k - 10,
                    t_start: t_end - 0.1,
                    t_end,
                    skill: skill.into(),
                    skill_t: t_end - since,
                    truth: truth(mid + 1e-6).into(),
                    truth_fraction: 1.0,
                    label: String::new(),
                    phi_x_cm: 0.0,
                    phi_z_cm: 0.0,
                    force_z: force(t_end) as f32,
                    force_norm: force(t_end) as f32,
                    audio_rms: [0.0; 4],
                    features,
                }
            })
            .collect()
    }

    #[test]
    fn the_paper_labels_move_the_skill_switch_onto_the_force_event() {
        for noise in [0.0, 0.1] {
            let mut rows = hit(noise);
            label_episode(&mut rows, LabelSource::Paper);
            let label = |t: f64| {
                rows.iter()
                    .find(|r| (r.t_end - t).abs() < 1e-6)
                    .map(|r| r.label.clone())
                    .unwrap_or_default()
            };
            // The window (0.55, 0.65] is mostly after the strike, though the skill switched at
            // its end: it is a hit. The moves around it are in the air.
            assert_eq!(label(0.65), "hitting_board", "noise {noise}");
            assert_eq!(label(0.6), "in_air", "noise {noise}");
            assert_eq!(label(0.9), "hitting_board", "noise {noise}");
            assert_eq!(label(1.4), "in_air", "noise {noise}");
            let mut a = Agreement::default();
            a.add(&rows);
            assert!(a.accuracy() >= 0.95, "noise {noise}: {:?}", a.counts);
        }
    }

    #[test]
    fn truth_labels_copy_the_truth_and_the_agreement_counts_per_class() {
        let mut rows = hit(0.0);
        label_episode(&mut rows, LabelSource::Truth);
        assert!(rows.iter().all(|r| r.label == r.truth));
        rows[0].label = "hitting_board".into();
        let mut a = Agreement::default();
        a.add(&rows);
        assert_eq!(a.total(), rows.len());
        let air = &a.per_class()[0];
        assert_eq!(air.0, ContactState::InAir);
        assert!(air.2 < 1.0 && air.3 == 1.0, "{air:?}");
        assert_eq!("paper".parse::<LabelSource>(), Ok(LabelSource::Paper));
        assert!("guess".parse::<LabelSource>().is_err());
    }
}
