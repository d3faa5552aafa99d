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
            "True once an event of the given kind was posted since the enclosing Until, Repeat or Retry iteration began (or since the run began).",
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
}

fn build_event(p: EventParams, ctx: &mut BuildContext<'_>) -> Result<EventSeen, BuildError> {
    Ok(EventSeen {
        kind: ctx.event(&p.is),
    })
}

/// `core.event`: an event of a kind since the current scope began.
#[derive(Debug)]
struct EventSeen {
    kind: EventKind,
}

impl Condition for EventSeen {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        Ok(ctx.blackboard.event_since(self.kind, ctx.scope_start))
    }
}
