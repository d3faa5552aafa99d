//! `motion.below`: a condition, true when an arm's tool is at or below a stored height plus a margin.
//!
//! It is the position side of "the knife reached the board": with the board's height stored by the
//! localisation (`store: "board"`), `Until(Skill("slice_dmp", …), Fallback([Condition("event", (is:
//! "hit_board")), Condition("below", (key: "board", margin: 0.002))]))` stops slicing when a monitor
//! hears the board or when the edge is down there, whichever comes first.

use crate::common::{arm_state, parse};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Condition, Factory, KeyId, Literal, NodeError, NodeKind, NodeSpec,
    ParamSpec, ParamType, TickContext, Value, ValueType,
};

/// The spec.
pub fn spec() -> NodeSpec {
    NodeSpec {
        name: "motion.below".into(),
        kind: NodeKind::Condition,
        summary: "True when the tool is at or below the height of a stored pose plus a margin."
            .into(),
        params: vec![
            ParamSpec::optional(
                "arm",
                ParamType::Arm,
                Literal::Text("knife".into()),
                "The arm whose tool is checked.",
            ),
            ParamSpec::required(
                "key",
                ParamType::Key,
                "Blackboard key of the stored pose (the board).",
            ),
            ParamSpec::optional(
                "margin",
                ParamType::NUMBER,
                Literal::Number(0.002),
                "Height above the stored pose (m) that counts as reached.",
            ),
        ],
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    arm: String,
    key: String,
    margin: f64,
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

fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Condition>, BuildError> {
    let p: Params = parse("below", config)?;
    let arm = ctx.arm("arm", &p.arm)?;
    if !p.margin.is_finite() {
        return Err(BuildError::param(
            "margin",
            "`margin` must be a finite number of metres",
        ));
    }
    let key = ctx
        .blackboard
        .declare(&p.key, ValueType::Pose)
        .map_err(|e| BuildError::param("key", e.to_string()))?;
    Ok(Box::new(Below {
        arm,
        key,
        margin: p.margin,
    }))
}

/// The factory.
pub fn factory() -> (NodeSpec, Factory) {
    (spec(), Factory::Condition(Box::new(build)))
}
