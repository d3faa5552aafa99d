//! `motion.below`: a condition, true when an arm's tool is at or below a stored height plus a margin.
//!
//! It is the position side of "the knife reached the board": with the board's height stored by the
//! localisation (`store: "board"`), `Until(Skill("slice_dmp", …), Fallback([Condition("event", (is:
//! "hit_board")), Condition("below", (key: "board", margin: 0.002))]))` stops slicing when a monitor
//! hears the board or when the edge is down there, whichever comes first.

use crate::common::arm_state;
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Condition, KeyId, NodeError, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "motion.below";
/// The one-line summary.
pub const SUMMARY: &str =
    "True when the tool is at or below the height of a stored pose plus a margin.";

/// The parameters of `motion.below`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm whose tool is checked.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Blackboard key of the stored pose (the board).
    #[param(key, example = "board")]
    pub key: String,
    /// Height above the stored pose (m) that counts as reached.
    #[param(default = 0.002)]
    pub margin: f64,
}

/// The condition.
#[derive(Debug)]
pub struct Below {
    arm: usize,
    key: KeyId,
    margin: f64,
}

impl Condition for Below {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        let z = arm_state(ctx.obs, self.arm)?.pose.translation.vector.z;
        match ctx.blackboard.get(self.key) {
            Some(Value::Pose(p)) => Ok(z <= p.translation.vector.z + self.margin),
            // Nothing stored yet: nothing to be below.
            _ => Ok(false),
        }
    }
}

/// Builds the condition from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Below, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    if !p.margin.is_finite() {
        return Err(BuildError::param(
            "margin",
            "`margin` must be a finite number of metres",
        ));
    }
    let key = ctx.reads("key", &p.key, ValueType::Pose)?;
    Ok(Below {
        arm,
        key,
        margin: p.margin,
    })
}
