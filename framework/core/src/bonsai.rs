//! The same tree as a `bonsai_bt::Behavior`, for interoperability and as the reference semantics of
//! the engine.
//!
//! Every construct has a bonsai-bt form: `Retry(n)` becomes a `Select` of `n` copies of its child and
//! `Repeat(n)` a `Sequence` of `n` copies (bonsai-bt has neither), `ForceFailure` is
//! `Invert(AlwaysSucceed(…))`, `Until(body, cond)` is `Race([body, cond-as-a-wait])`. Leaves become
//! `Action(BonsaiLeaf)` carrying the leaf's id, since bonsai-bt gives actions no identity of its own.
//! What bonsai-bt cannot express is halting: its ticks of this behavior never tell a pre-empted leaf.

use crate::tree::format::{ControlOp, DecoratorOp, ParallelPolicy};
use crate::tree::load::{PlanKind, PlanNode};
use bonsai_bt::Behavior;
use serde::{Deserialize, Serialize};

/// A leaf as a bonsai-bt action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BonsaiLeaf {
    /// Tick leaf `id` once.
    Tick(u32),
    /// Return Running until leaf `id` (a condition) succeeds, then Success.
    WaitFor(u32),
    /// Fail at once (the `Fail` node).
    Fail,
}

/// Largest number of copies an unrolled `Retry` or `Repeat` may make.
pub const MAX_UNROLL: u32 = 1000;

/// Compiles an inlined tree to a bonsai-bt behavior; `None` when a `Repeat` has no count or a count
/// above [`MAX_UNROLL`] (bonsai-bt would need a loop that never ends or an enormous tree).
pub fn to_behavior(n: &PlanNode) -> Option<Behavior<BonsaiLeaf>> {
    Some(match &n.kind {
        PlanKind::Control(op, cs) => {
            let kids: Option<Vec<_>> = cs.iter().map(to_behavior).collect();
            let kids = kids?;
            match op {
                ControlOp::Sequence => Behavior::Sequence(kids),
                ControlOp::ReactiveSequence => Behavior::Sequence(kids).memory(false),
                ControlOp::Fallback => Behavior::Select(kids),
                ControlOp::ReactiveFallback => Behavior::Select(kids).memory(false),
                ControlOp::Parallel(ParallelPolicy::All) => Behavior::WhenAll(kids),
                ControlOp::Parallel(ParallelPolicy::Any) => Behavior::WhenAny(kids),
                ControlOp::Parallel(ParallelPolicy::Race) => Behavior::Race(kids),
            }
        }
        PlanKind::Decorator(op, c) => {
            let c = Box::new(to_behavior(c)?);
            match op {
                DecoratorOp::Invert => Behavior::Invert(c),
                DecoratorOp::ForceSuccess => Behavior::AlwaysSucceed(c),
                _ => Behavior::Invert(Box::new(Behavior::AlwaysSucceed(c))),
            }
        }
        PlanKind::Timeout(s, c) => Behavior::Timeout(*s, Box::new(to_behavior(c)?)),
        PlanKind::Retry(k, c) if *k <= MAX_UNROLL => {
            Behavior::Select(vec![to_behavior(c)?; *k as usize])
        }
        PlanKind::Repeat(Some(k), c) if *k <= MAX_UNROLL => {
            Behavior::Sequence(vec![to_behavior(c)?; *k as usize])
        }
        PlanKind::Retry(..) | PlanKind::Repeat(..) => return None,
        PlanKind::Until(b, c) => {
            let cond = match &c.kind {
                PlanKind::Leaf(i) => Behavior::Action(BonsaiLeaf::WaitFor(*i as u32)),
                _ => return None,
            };
            Behavior::Race(vec![to_behavior(b)?, cond])
        }
        PlanKind::Wait(s) => Behavior::Wait(*s),
        PlanKind::Leaf(i) => Behavior::Action(BonsaiLeaf::Tick(*i as u32)),
        PlanKind::Succeed => Behavior::AlwaysSucceed(Box::new(Behavior::Action(BonsaiLeaf::Fail))),
        PlanKind::Fail => Behavior::Action(BonsaiLeaf::Fail),
        PlanKind::SubTree(_, body) => to_behavior(body)?,
    })
}
