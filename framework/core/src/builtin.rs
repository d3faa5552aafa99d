//! The framework's own node kinds (package `sous.core`).

use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Condition, EventKind, NodeError, Package, RegisterError, Registrar,
    TickContext,
};
use sous_derive::NodeParams;

/// The `sous.core` package: conditions on the event log.
#[derive(Debug, Clone, Copy, Default)]
pub struct CorePackage;

impl Package for CorePackage {
    fn id(&self) -> &str {
        "sous.core"
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.condition(
            "core.event",
            "True once an event of the given kind was posted since the enclosing Until, Repeat or Retry iteration began (or since the run began), and, with `within`, in the last `within` seconds.",
            build_event,
        )
    }
}

/// The parameters of `core.event`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
struct EventParams {
    /// The event kind, as monitors post it (`hit_board`, `contact_z`).
    #[param(event, example = "hit_board")]
    is: String,
    /// Only an event posted in the last this many seconds counts: what a monitor heard while
    /// something else was happening (a hard rind a second ago) does not say what happens now.
    #[param(min = 0.0, max = 3600.0)]
    #[serde(default)]
    within: Option<f64>,
}

fn build_event(p: EventParams, ctx: &mut BuildContext<'_>) -> Result<EventSeen, BuildError> {
    Ok(EventSeen {
        kind: ctx.event(&p.is),
        within: p.within,
    })
}

/// `core.event`: an event of a kind since the current scope began (and within a time, if given).
#[derive(Debug)]
struct EventSeen {
    kind: EventKind,
    within: Option<f64>,
}

impl Condition for EventSeen {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        let since = match self.within {
            Some(w) => ctx.scope_start.max(ctx.t - w),
            None => ctx.scope_start,
        };
        Ok(ctx.blackboard.event_since(self.kind, since))
    }
}
