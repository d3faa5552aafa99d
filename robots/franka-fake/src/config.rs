//! The configuration of a fake robot (`FakeRobot(...)` in RON) and the faults it can be told to
//! inject.
//!
//! Every field has a default, so `FakeRobot()` is a valid file: an FCI v5 Panda in its ready pose,
//! free space, 0.05 N of wrench noise, no faults. A fuller example:
//!
//! ```ron
//! FakeRobot(
//!     version: V5,
//!     q0: (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
//!     surface: Some(Surface(z: 0.02, stiffness: 3.0e4, damping: 100.0)),
//!     joint_friction: 1.0,
//!     wrench_noise: 0.05,
//!     seed: 7,
//!     max_missed_commands: 20,
//!     faults: [
//!         Reflex(at: 1.0, reason: "cartesian_reflex"),
//!         LoseStates(at: 2.5, count: 30),
//!         Disconnect(at: 4.0),
//!     ],
//!     hand: Some(HandGuide(
//!         waypoints: [((0.31, 0.0, 0.49), 0.0), ((0.40, 0.05, 0.45), 2.0)],
//!         stiffness: 300.0,
//!     )),
//! )
//! ```
//!
//! Fault times (`at`) are seconds after the first `Move` the fake accepted; hand waypoint times are
//! seconds after the first client connected.

use std::path::Path;

use serde::Deserialize;

use crate::arm::{ArmKind, JointLimits};
use crate::error::FakeError;

/// Which FCI protocol the fake speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum FakeFci {
    /// FCI v5: the Franka Emika Robot (Panda, FER), libfranka 0.9.
    #[default]
    V5,
    /// FCI v10: the Franka Research 3, libfranka 0.21. The arm model is then the FR3's.
    V10,
}

/// The Panda's ready pose `(0, -π/4, 0, -3π/4, 0, π/2, π/4)`, libfranka's examples' start.
pub const READY_POSE: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];

/// The identity transform, column-major.
pub const IDENTITY: [f64; 16] = [
    1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
];

/// The fake robot's configuration. See the [module docs](self) for the RON form.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "FakeRobot")]
pub struct FakeConfig {
    /// The protocol version (and with it the arm: FER for v5, FR3 for v10).
    pub version: FakeFci,
    /// Initial joint positions (rad); must lie inside the arm's joint limits.
    pub q0: [f64; 7],
    /// A horizontal surface (table, board) in the arm's base frame, or free space.
    pub surface: Option<Surface>,
    /// Viscous joint friction (Nm·s/rad), the same on every joint.
    pub joint_friction: f64,
    /// Standard deviation of the noise on each reported wrench component (N, Nm).
    pub wrench_noise: f64,
    /// Seed of the noise; the same seed gives the same noise sequence.
    pub seed: u64,
    /// `F_T_NE`, the flange-to-nominal-end-effector transform Desk would hold for the mounted
    /// tool, column-major.
    pub flange_to_nominal_ee: [f64; 16],
    /// How many consecutive cycles of a motion may pass without a command before the fake aborts
    /// the motion with a `communication_constraints_violation` reflex, as the control box does.
    pub max_missed_commands: usize,
    /// Faults to inject at given times.
    pub faults: Vec<TimedFault>,
    /// A scripted hand that guides the arm while no motion runs.
    pub hand: Option<HandGuide>,
}

impl Default for FakeConfig {
    fn default() -> Self {
        FakeConfig {
            version: FakeFci::V5,
            q0: READY_POSE,
            surface: None,
            joint_friction: 1.0,
            wrench_noise: 0.05,
            seed: 1,
            flange_to_nominal_ee: IDENTITY,
            max_missed_commands: 20,
            faults: Vec::new(),
            hand: None,
        }
    }
}

/// A horizontal surface at height `z` of the base frame that pushes up on the end-effector point
/// when it is below `z`: `stiffness · depth + damping · (−v_z)`, never pulling.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "Surface")]
pub struct Surface {
    /// Height of the surface in the base frame (m).
    pub z: f64,
    /// Contact stiffness (N/m).
    pub stiffness: f64,
    /// Contact damping (N·s/m).
    pub damping: f64,
}

impl Default for Surface {
    fn default() -> Self {
        Surface {
            z: 0.02,
            stiffness: 3.0e4,
            damping: 100.0,
        }
    }
}

/// A scripted hand that drags the end effector through waypoints while no motion runs, the way a
/// person guides the arm in Desk's guiding mode.
///
/// The hand pulls the end-effector point towards the waypoint interpolated linearly in time with a
/// Cartesian spring-damper, and holds the end effector's orientation at the one it had when the hand
/// took hold. Before the first waypoint's time and after the last one the hand does not touch the
/// arm. While it does, the robot reports `Guiding` mode and refuses motions, as a real one does
/// while its guiding button is held.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "HandGuide")]
pub struct HandGuide {
    /// `((x, y, z), t)`: a point in the base frame (m) and its time (s), times non-decreasing.
    pub waypoints: Vec<([f64; 3], f64)>,
    /// Translational stiffness of the hand (N/m).
    pub stiffness: f64,
    /// Translational damping of the hand (N·s/m).
    pub damping: f64,
    /// Rotational stiffness holding the end effector's orientation (Nm/rad).
    pub rotational_stiffness: f64,
    /// Rotational damping (Nm·s/rad).
    pub rotational_damping: f64,
}

impl Default for HandGuide {
    fn default() -> Self {
        HandGuide {
            waypoints: Vec::new(),
            stiffness: 300.0,
            damping: 30.0,
            rotational_stiffness: 10.0,
            rotational_damping: 1.0,
        }
    }
}

/// A fault the fake can inject.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub enum Fault {
    /// Do not send the next `count` state datagrams (a burst of lost packets). The robot's clock
    /// (`message_id`) keeps running, so the client sees the gap.
    LoseStates {
        /// How many consecutive states are lost.
        count: usize,
    },
    /// A reflex with the given libfranka error name (e.g. `cartesian_reflex`): a running motion is
    /// aborted with `ReflexAborted`, and the robot stays in `Reflex` mode until
    /// `automatic_error_recovery`. A name that is not one of [`franka::ERROR_NAMES`] fires the
    /// reflex with no error flag set.
    Reflex {
        /// The libfranka error name.
        reason: String,
    },
    /// Close the client's TCP connection; the state stream stops a few cycles later.
    Disconnect,
}

/// A fault at a time, in seconds after the first `Move` the fake accepted.
///
/// In RON the time sits beside the fault's own fields: `LoseStates(at: 1.0, count: 30)`,
/// `Reflex(at: 2.0, reason: "cartesian_reflex")`, `Disconnect(at: 3.0)`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(from = "TimedFaultForm")]
pub struct TimedFault {
    /// Seconds after the first `Move`.
    pub at: f64,
    /// The fault.
    pub fault: Fault,
}

/// The RON spelling of [`TimedFault`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
enum TimedFaultForm {
    LoseStates { at: f64, count: usize },
    Reflex { at: f64, reason: String },
    Disconnect { at: f64 },
}

impl From<TimedFaultForm> for TimedFault {
    fn from(form: TimedFaultForm) -> Self {
        match form {
            TimedFaultForm::LoseStates { at, count } => TimedFault {
                at,
                fault: Fault::LoseStates { count },
            },
            TimedFaultForm::Reflex { at, reason } => TimedFault {
                at,
                fault: Fault::Reflex { reason },
            },
            TimedFaultForm::Disconnect { at } => TimedFault {
                at,
                fault: Fault::Disconnect,
            },
        }
    }
}

/// A validation failure: the top-level field it is about and what is wrong.
struct Invalid {
    field: &'static str,
    message: String,
}

fn invalid(field: &'static str, message: String) -> Invalid {
    Invalid { field, message }
}

fn check_finite(field: &'static str, what: &str, value: f64) -> Result<(), Invalid> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{what} = {value} is not finite")))
    }
}

/// Largest surface stiffness (N/m), surface damping (N·s/m), joint friction (Nm·s/rad) and wrench
/// noise (N) a fake accepts: the contact stays stable in the arm's 4 kHz integration, and the
/// noise below the force limits a run works with.
const MAX_SURFACE_STIFFNESS: f64 = 1.0e7;
const MAX_SURFACE_DAMPING: f64 = 1.0e3;
const MAX_JOINT_FRICTION: f64 = 100.0;
const MAX_WRENCH_NOISE: f64 = 100.0;
/// Largest hand stiffness (N/m, Nm/rad) and damping (N·s/m, Nm·s/rad).
const MAX_HAND_STIFFNESS: f64 = 1.0e4;
const MAX_HAND_DAMPING: f64 = 1.0e3;

fn check_at_most(
    field: &'static str,
    what: &str,
    value: f64,
    max: f64,
    unit: &str,
) -> Result<(), Invalid> {
    if value > max {
        return Err(invalid(
            field,
            format!(
                "{what} = {} is above {max} {unit}",
                sous_api::format_float(value)
            ),
        ));
    }
    Ok(())
}

fn check_non_negative(field: &'static str, what: &str, value: f64) -> Result<(), Invalid> {
    check_finite(field, what, value)?;
    if value < 0.0 {
        return Err(invalid(field, format!("{what} = {value} is negative")));
    }
    Ok(())
}

impl FakeConfig {
    /// Checks every value: finite, in range, `q0` inside the joint limits, `flange_to_nominal_ee`
    /// a rigid transform, reflex reasons libfranka error names. The message names the field.
    pub fn validate(&self) -> Result<(), String> {
        self.check()
            .map_err(|e| format!("{}: {}", e.field, e.message))
    }

    fn check(&self) -> Result<(), Invalid> {
        let limits = JointLimits::of(ArmKind::of(self.version));
        for (i, &q) in self.q0.iter().enumerate() {
            check_finite("q0", &format!("q0[{i}]"), q)?;
            if q < limits.lower[i] || q > limits.upper[i] {
                return Err(invalid(
                    "q0",
                    format!(
                        "q0[{i}] = {q} is outside the joint limits [{}, {}]",
                        limits.lower[i], limits.upper[i]
                    ),
                ));
            }
        }
        if let Some(surface) = &self.surface {
            check_finite("surface", "surface.z", surface.z)?;
            check_non_negative("surface", "surface.stiffness", surface.stiffness)?;
            check_non_negative("surface", "surface.damping", surface.damping)?;
            // Above these the arm's 4 kHz integration of the contact is no longer stable.
            check_at_most(
                "surface",
                "surface.z",
                surface.z.abs(),
                2.0,
                "m from the base",
            )?;
            check_at_most(
                "surface",
                "surface.stiffness",
                surface.stiffness,
                MAX_SURFACE_STIFFNESS,
                "N/m",
            )?;
            check_at_most(
                "surface",
                "surface.damping",
                surface.damping,
                MAX_SURFACE_DAMPING,
                "N·s/m",
            )?;
        }
        check_non_negative("joint_friction", "joint_friction", self.joint_friction)?;
        check_at_most(
            "joint_friction",
            "joint_friction",
            self.joint_friction,
            MAX_JOINT_FRICTION,
            "Nm·s/rad",
        )?;
        check_non_negative("wrench_noise", "wrench_noise", self.wrench_noise)?;
        check_at_most(
            "wrench_noise",
            "wrench_noise",
            self.wrench_noise,
            MAX_WRENCH_NOISE,
            "N",
        )?;
        check_transform("flange_to_nominal_ee", &self.flange_to_nominal_ee)?;
        if self.max_missed_commands == 0 {
            return Err(invalid(
                "max_missed_commands",
                "max_missed_commands must be at least 1".to_string(),
            ));
        }
        for (i, timed) in self.faults.iter().enumerate() {
            check_non_negative("faults", &format!("faults[{i}].at"), timed.at)?;
            match &timed.fault {
                Fault::LoseStates { count } if *count == 0 => {
                    return Err(invalid(
                        "faults",
                        format!("faults[{i}].count must be at least 1"),
                    ));
                }
                Fault::Reflex { reason } if franka::Errors::index_of(reason).is_none() => {
                    return Err(invalid(
                        "faults",
                        format!(
                            "faults[{i}].reason `{reason}` is not a libfranka error name \
                             (e.g. cartesian_reflex, joint_reflex, communication_constraints_violation)"
                        ),
                    ));
                }
                _ => {}
            }
        }
        if let Some(hand) = &self.hand {
            hand.check().map_err(|message| invalid("hand", message))?;
        }
        Ok(())
    }

    /// Parses a configuration from RON text and validates it; `path` names the text in errors.
    ///
    /// Syntax and schema errors carry ron's line and column; a value that parses but is out of
    /// range is located at its top-level field.
    pub fn from_ron(text: &str, path: &Path) -> Result<FakeConfig, FakeError> {
        let config: FakeConfig =
            ron::Options::default()
                .from_str(text)
                .map_err(|e: ron::error::SpannedError| FakeError::Syntax {
                    path: path.to_path_buf(),
                    line: e.span.start.line,
                    col: e.span.start.col,
                    message: e.code.to_string(),
                })?;
        config.check().map_err(|e| {
            let (line, col) = locate_field(text, e.field);
            FakeError::Syntax {
                path: path.to_path_buf(),
                line,
                col,
                message: format!("{}: {}", e.field, e.message),
            }
        })?;
        Ok(config)
    }

    /// Reads, parses and validates a RON configuration file.
    pub fn load(path: &Path) -> Result<FakeConfig, FakeError> {
        // Capped like every file sous reads: `/dev/zero` is refused, not read into memory.
        let text = sous_api::input::read_text(path).map_err(|e| FakeError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        FakeConfig::from_ron(&text, path)
    }
}

impl HandGuide {
    /// Checks the waypoints (at least one, finite, times non-decreasing) and the gains.
    pub fn validate(&self) -> Result<(), String> {
        self.check()
    }

    fn check(&self) -> Result<(), String> {
        if self.waypoints.is_empty() {
            return Err("hand.waypoints is empty".to_string());
        }
        let mut previous = f64::NEG_INFINITY;
        for (i, (point, t)) in self.waypoints.iter().enumerate() {
            if point.iter().any(|v| !v.is_finite()) || !t.is_finite() {
                return Err(format!("hand.waypoints[{i}] is not finite"));
            }
            if *t < previous {
                return Err(format!(
                    "hand.waypoints[{i}] at t = {t} s comes before the previous one at {previous} s"
                ));
            }
            previous = *t;
        }
        for (name, value) in [
            ("hand.stiffness", self.stiffness),
            ("hand.damping", self.damping),
            ("hand.rotational_stiffness", self.rotational_stiffness),
            ("hand.rotational_damping", self.rotational_damping),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(format!("{name} = {value} must be finite and non-negative"));
            }
            let max = if name.ends_with("stiffness") {
                MAX_HAND_STIFFNESS
            } else {
                MAX_HAND_DAMPING
            };
            if value > max {
                return Err(format!("{name} = {value} is above {max}"));
            }
        }
        Ok(())
    }

    /// The hand's target at `t` seconds into its script, `None` outside the script's span.
    pub(crate) fn target(&self, t: f64) -> Option<[f64; 3]> {
        let (first, last) = (self.waypoints.first()?, self.waypoints.last()?);
        if t < first.1 || t > last.1 {
            return None;
        }
        for pair in self.waypoints.windows(2) {
            let ((a, ta), (b, tb)) = (pair[0], pair[1]);
            if t >= ta && t <= tb {
                let s = if tb > ta { (t - ta) / (tb - ta) } else { 1.0 };
                return Some(std::array::from_fn(|k| a[k] + s * (b[k] - a[k])));
            }
        }
        Some(last.0)
    }
}

/// A column-major 4x4 transform must be finite, have `(0, 0, 0, 1)` as its last row and an
/// orthonormal, right-handed rotation.
fn check_transform(field: &'static str, t: &[f64; 16]) -> Result<(), Invalid> {
    if t.iter().any(|v| !v.is_finite()) {
        return Err(invalid(field, format!("{field} is not finite")));
    }
    if t[3] != 0.0 || t[7] != 0.0 || t[11] != 0.0 || t[15] != 1.0 {
        return Err(invalid(
            field,
            format!("{field} must end its columns with (0, 0, 0, 1) (column-major 4x4)"),
        ));
    }
    let r = nalgebra::Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10]);
    let error = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if error > 1e-6 || r.determinant() < 0.0 {
        return Err(invalid(
            field,
            format!("{field} has no proper rotation (orthonormality error {error:.1e})"),
        ));
    }
    Ok(())
}

/// The 1-based line and column of the first `field:` in RON text, `(1, 1)` when it is absent
/// (a default value is wrong only if the default itself is, which a test rules out).
fn locate_field(text: &str, field: &str) -> (usize, usize) {
    for (line_index, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut search = 0;
        while let Some(found) = code[search..].find(field) {
            let start = search + found;
            let end = start + field.len();
            let before_ok = code[..start]
                .chars()
                .next_back()
                .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
            let after = code[end..].trim_start();
            if before_ok && after.starts_with(':') {
                return (line_index + 1, code[..start].chars().count() + 1);
            }
            search = end;
        }
    }
    (1, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_valid_and_the_empty_file_is_the_default() {
        assert_eq!(FakeConfig::default().validate(), Ok(()));
        let parsed = FakeConfig::from_ron("FakeRobot()", Path::new("x.ron")).unwrap();
        assert_eq!(parsed, FakeConfig::default());
    }

    #[test]
    fn the_documented_example_parses() {
        let text = r#"FakeRobot(
            version: V5,
            q0: (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
            surface: Some(Surface(z: 0.02, stiffness: 3.0e4, damping: 100.0)),
            faults: [
                Reflex(at: 1.0, reason: "cartesian_reflex"),
                LoseStates(at: 2.5, count: 30),
                Disconnect(at: 4.0),
            ],
            hand: Some(HandGuide(waypoints: [((0.31, 0.0, 0.49), 0.0), ((0.4, 0.05, 0.45), 2.0)], stiffness: 300.0)),
        )"#;
        let config = FakeConfig::from_ron(text, Path::new("x.ron")).unwrap();
        assert_eq!(config.surface.map(|s| s.stiffness), Some(3.0e4));
        assert_eq!(
            config.faults,
            vec![
                TimedFault {
                    at: 1.0,
                    fault: Fault::Reflex {
                        reason: "cartesian_reflex".into()
                    }
                },
                TimedFault {
                    at: 2.5,
                    fault: Fault::LoseStates { count: 30 }
                },
                TimedFault {
                    at: 4.0,
                    fault: Fault::Disconnect
                },
            ]
        );
        let hand = config.hand.unwrap();
        assert_eq!(hand.waypoints.len(), 2);
        assert_eq!(hand.damping, HandGuide::default().damping);
    }

    #[test]
    fn unknown_fields_are_located_errors() {
        let err = FakeConfig::from_ron("FakeRobot(\n  sufrace: None,\n)", Path::new("c.ron"))
            .unwrap_err();
        match err {
            FakeError::Syntax { line, message, .. } => {
                assert_eq!(line, 2);
                assert!(message.contains("sufrace"), "{message}");
            }
            other => panic!("expected a syntax error, got {other:?}"),
        }
        let err = FakeConfig::from_ron(
            "FakeRobot(faults: [Disconnect(at: 1.0, count: 3)])",
            Path::new("c.ron"),
        )
        .unwrap_err();
        assert!(err.to_string().contains("count"), "{err}");
    }

    #[test]
    fn out_of_range_values_name_their_field_and_line() {
        let text = "FakeRobot(\n  seed: 3,\n  q0: (0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0),\n)";
        let err = FakeConfig::from_ron(text, Path::new("c.ron")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "c.ron:3:3: q0: q0[3] = 0.5 is outside the joint limits [-3.0718, -0.0698]"
        );

        let mut config = FakeConfig {
            wrench_noise: -1.0,
            ..FakeConfig::default()
        };
        assert!(config.validate().unwrap_err().starts_with("wrench_noise:"));
        config.wrench_noise = 0.0;
        config.faults = vec![TimedFault {
            at: 0.0,
            fault: Fault::Reflex {
                reason: "bad_reason".into(),
            },
        }];
        assert!(config.validate().unwrap_err().contains("bad_reason"));
        config.faults.clear();
        config.flange_to_nominal_ee[0] = 2.0;
        assert!(
            config
                .validate()
                .unwrap_err()
                .starts_with("flange_to_nominal_ee:")
        );
        config.flange_to_nominal_ee = IDENTITY;
        config.hand = Some(HandGuide {
            waypoints: vec![([0.3, 0.0, 0.4], 1.0), ([0.3, 0.0, 0.4], 0.5)],
            ..HandGuide::default()
        });
        assert!(config.validate().unwrap_err().starts_with("hand:"));
        config.hand = None;
        config.max_missed_commands = 0;
        assert!(
            config
                .validate()
                .unwrap_err()
                .starts_with("max_missed_commands:")
        );
    }

    #[test]
    fn the_hand_interpolates_linearly_between_waypoints() {
        let hand = HandGuide {
            waypoints: vec![([0.0, 0.0, 0.0], 1.0), ([1.0, 2.0, 0.0], 3.0)],
            ..HandGuide::default()
        };
        assert_eq!(hand.target(0.5), None);
        assert_eq!(hand.target(2.0), Some([0.5, 1.0, 0.0]));
        assert_eq!(hand.target(3.0), Some([1.0, 2.0, 0.0]));
        assert_eq!(hand.target(3.5), None);
    }
}
