//! One row of the dataset: a window of an episode, its features, its context and its labels.

use sous_features::layout::PAPER_LEN;

/// Microphones whose loudness a row keeps beside the features (the paper's rig has four).
pub const MICS: usize = sous_features::layout::N_MICS;

/// One window of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowRow {
    /// The episode: `protocol/food/seed`.
    pub episode: String,
    /// The collection protocol (`board_hits`, `food_hits`, `slicing`, …).
    pub protocol: String,
    /// The food on the board, by class name.
    pub food: String,
    /// The simulator seed of the episode.
    pub seed: u64,
    /// Position of the window in its episode, from 0.
    pub index: u32,
    /// Start and end of the window (s since the episode began).
    pub t_start: f64,
    /// End of the window (s since the episode began).
    pub t_end: f64,
    /// The knife arm's skill running at the window's end (its node kind, `move_until_contact`), empty
    /// when none runs.
    pub skill: String,
    /// Seconds since that skill started, at the window's end.
    pub skill_t: f64,
    /// The simulator's true contact state that covers most of the window (a
    /// [`ContactState`](sous_api::ContactState) name), empty on a robot.
    pub truth: String,
    /// Fraction of the window's control cycles in the `truth` state.
    pub truth_fraction: f32,
    /// The label a network is trained on: a contact state name, given by `sous label` (empty when
    /// not labelled).
    pub label: String,
    /// The food's slicing φ (cm) from the catalog, the regression net's targets (0 for foods that
    /// cannot be cut, as the paper labels them).
    pub phi_x_cm: f32,
    /// φ_z (cm).
    pub phi_z_cm: f32,
    /// The knife's force along world z at the window's end (N; positive pushes the knife up).
    pub force_z: f32,
    /// The knife's force magnitude at the window's end (N).
    pub force_norm: f32,
    /// RMS of each microphone's samples in the window.
    pub audio_rms: [f32; MICS],
    /// The paper's 832 features, in the layout of [`sous_features::layout`].
    pub features: Vec<f32>,
}

impl WindowRow {
    /// Number of features of a row.
    pub const FEATURES: usize = PAPER_LEN;
}
