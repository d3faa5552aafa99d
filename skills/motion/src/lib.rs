//! Motion skills: move until contact, relative and absolute minimum-jerk moves, hold, lift, press and
//! the tong hold, as the package `sous.motion`.
//!
//! Every skill commands one arm through a Cartesian impedance target ([`sous_api::ArmCommand`]) and
//! generates smooth targets (minimum-jerk profiles, or constant velocity after a ramp), so the safety
//! envelope's speed limit never has to cut in. The skills mirror frankapy's: `move_to` and
//! `move_relative` are `goto_pose` (minimum-jerk trajectory, impedance controller, final-pose
//! termination), `move_until_contact` is `goto_pose` with force thresholds (contact termination), and
//! the robot's own contact flags are used wherever the backend reports them
//! ([`sous_api::Capabilities::contact_flags`]), with no special case for hardware.
//!
//! | node | what it does | ends |
//! |---|---|---|
//! | `motion.move_until_contact` | constant-speed move along a direction | contact (success), `max_travel` or a virtual floor (failure) |
//! | `motion.move_relative` | minimum-jerk move by an offset | arrived (success), blocked (failure) |
//! | `motion.move_to` | minimum-jerk move to a position or a stored pose | arrived (success), blocked (failure) |
//! | `motion.lift` | minimum-jerk move straight up | arrived (success), blocked (failure) |
//! | `motion.hold` | holds still | after `duration`, or never |
//! | `motion.press` | pushes with a growing, bounded force | sank in (success), did not give (failure) |
//! | `motion.tong_hold` | tongs onto the food, close, press | never (runs until halted) |
//! | `motion.progress` | watches an arm another skill moves; commands nothing | stall or overload (failure), never otherwise |
//! | `motion.below` (condition) | is the tool at or below a stored height? | — |
//! | `motion.clear_of` (condition) | is a stored pose plus an offset clear of another arm's tool? | — |
//!
//! Failures are [`sous_api::NodeError`]s with a message for people ("the knife arm found no contact
//! within 100.0 mm of travel"); after one, and after a halt, the executor holds the arm still where it
//! was measured.

mod common;
pub mod contact;
pub mod hold;
pub mod moves;
pub mod press;
pub mod progress;
pub mod reached;
pub mod tong;

pub use common::min_jerk;
use sous_api::{Package, RegisterError, Registrar};

/// The package id trees name in `requires`.
pub const PACKAGE_ID: &str = "sous.motion";

/// The `sous.motion` package: registers every skill of this crate.
#[derive(Debug, Clone, Copy, Default)]
pub struct MotionPackage;

impl Package for MotionPackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.skill(contact::NAME, contact::SUMMARY, contact::build)?;
        r.skill(hold::NAME, hold::SUMMARY, hold::build)?;
        r.skill(press::NAME, press::SUMMARY, press::build)?;
        r.skill(tong::NAME, tong::SUMMARY, tong::build)?;
        r.condition(reached::NAME, reached::SUMMARY, reached::build)?;
        r.condition(
            reached::CLEAR_OF,
            reached::CLEAR_OF_SUMMARY,
            reached::build_clear_of,
        )?;
        r.skill(progress::NAME, progress::SUMMARY, progress::build)?;
        r.skill(
            moves::MOVE_RELATIVE,
            moves::MOVE_RELATIVE_SUMMARY,
            moves::build_relative,
        )?;
        r.skill(moves::MOVE_TO, moves::MOVE_TO_SUMMARY, moves::build_to)?;
        r.skill(moves::LIFT, moves::LIFT_SUMMARY, moves::build_lift)
    }
}
