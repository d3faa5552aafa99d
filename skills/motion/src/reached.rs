//! `motion.below`: a condition, true when an arm's tool is at or below a stored height plus a margin.
//!
//! It is the position side of "the knife reached the board": with the board's height stored by the
//! localisation (`store: "board"`), `Until(Skill("slice_dmp", …), Fallback([Condition("event", (is:
//! "hit_board")), Condition("below", (key: "board", margin: 0.002))]))` stops slicing when a monitor
//! hears the board or when the edge is down there, whichever comes first.
//!
//! `motion.clear_of`: a condition, true when a point given by a stored pose and an offset (where the
//! next cut goes) lies at least a margin from another arm's tool, measured across the board (x and
//! y). The cut tree asks it before each slice: the safety envelope keeps the knife out of the tong
//! tips' sphere, so a slice that would be cut beside them can never come down; the tree says so
//! before the knife moves instead of failing on the way.

use crate::common::{arm_state, finite_vector};
use serde::Deserialize;
use sous_api::nalgebra::Vector3;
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

/// The registered name of the clearance condition.
pub const CLEAR_OF: &str = "motion.clear_of";
/// Its one-line summary.
pub const CLEAR_OF_SUMMARY: &str = "True when a stored pose plus an offset lies at least a margin from another arm's tool, across the board (x, y).";

/// The parameters of `motion.clear_of`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct ClearOfParams {
    /// Blackboard key of the stored pose the point is taken from (the food's cut end).
    #[param(key, example = "cut")]
    pub from_key: String,
    /// Added to the stored pose along x (m).
    #[param(default = 0.0)]
    pub dx: f64,
    /// Added to the stored pose along y (m).
    #[param(default = 0.0)]
    pub dy: f64,
    /// The arm whose tool the point must keep away from.
    #[param(arm, default = "tong")]
    pub other: String,
    /// Smallest distance (m) across the board between the point and that tool.
    #[param(default = 0.012, min = 0.0, max = 1.0)]
    pub margin: f64,
}

/// The clearance condition.
#[derive(Debug)]
pub struct ClearOf {
    key: KeyId,
    offset: Vector3<f64>,
    other: usize,
    margin: f64,
}

impl Condition for ClearOf {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        let tool = arm_state(ctx.obs, self.other)?.pose.translation.vector;
        match ctx.blackboard.get(self.key) {
            Some(Value::Pose(p)) => {
                let d = p.translation.vector + self.offset - tool;
                Ok(d.x.hypot(d.y) >= self.margin)
            }
            // Nothing stored: no point to be clear of anything.
            _ => Ok(false),
        }
    }
}

/// Builds `motion.clear_of` from its parameters.
pub fn build_clear_of(p: ClearOfParams, ctx: &mut BuildContext<'_>) -> Result<ClearOf, BuildError> {
    let other = ctx.arm("other", &p.other)?;
    let offset = finite_vector("dx", (p.dx, p.dy, 0.0))?;
    let key = ctx.reads("from_key", &p.from_key, ValueType::Pose)?;
    Ok(ClearOf {
        key,
        offset,
        other,
        margin: p.margin,
    })
}
