//! Checks of the inlined tree as a whole: which nodes can take time, and loops that could never
//! end.

use super::load::{LeafPlan, LeafPlanKind, PlanKind, PlanNode};
use crate::diag::Diagnostics;
use sous_api::NodeKind;

/// Whether a node can ever return Running, i.e. can take time.
pub fn can_take_time(n: &PlanNode, leaves: Option<&[LeafPlan]>) -> bool {
    match &n.kind {
        PlanKind::Control(_, children) => children.iter().any(|c| can_take_time(c, leaves)),
        PlanKind::Decorator(_, c)
        | PlanKind::Timeout(_, c)
        | PlanKind::Retry(_, c)
        | PlanKind::Repeat(_, c)
        | PlanKind::SubTree(_, c) => can_take_time(c, leaves),
        PlanKind::Until(b, c) => can_take_time(b, leaves) || can_take_time(c, leaves),
        PlanKind::Wait(s) => *s > 0.0,
        PlanKind::Leaf(i) => match leaves.and_then(|l| l.get(*i)) {
            Some(LeafPlan {
                kind: LeafPlanKind::Registered { kind, .. },
                ..
            }) => *kind == NodeKind::Skill,
            Some(_) => false,
            None => true,
        },
        PlanKind::Succeed | PlanKind::Fail => false,
    }
}

/// Refuses a `Repeat` without a count around a body that never takes time: it would spin forever
/// inside one cycle.
pub(super) fn check_loops(n: &PlanNode, leaves: &[LeafPlan], diags: &mut Diagnostics) {
    if let PlanKind::Repeat(None, body) = &n.kind
        && !can_take_time(body, Some(leaves))
    {
        {
            diags.error_help(
                &n.file,
                n.span,
                "this `Repeat` has no count and its body can never take time: it would never end and do nothing but repeat every cycle (bonsai-bt, into which trees compile, would loop forever within one tick)",
                Some("give it a count, or put a skill or a `Wait` in its body".into()),
            );
        }
    }
    match &n.kind {
        PlanKind::Control(_, cs) => cs.iter().for_each(|c| check_loops(c, leaves, diags)),
        PlanKind::Decorator(_, c)
        | PlanKind::Timeout(_, c)
        | PlanKind::Retry(_, c)
        | PlanKind::Repeat(_, c)
        | PlanKind::SubTree(_, c) => check_loops(c, leaves, diags),
        PlanKind::Until(b, c) => {
            check_loops(b, leaves, diags);
            check_loops(c, leaves, diags);
        }
        _ => {}
    }
}
