//! The framework's own node kinds (package `sous.core`).

use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Condition, EventKind, Factory, NodeError, NodeKind, NodeSpec,
    Package, ParamSpec, ParamType, RegisterError, Registrar, TickContext,
};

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
        r.register(
            NodeSpec {
                name: "core.event".into(),
                kind: NodeKind::Condition,
                summary: "True once an event of the given kind was posted since the enclosing Until, Repeat or Retry iteration began (or since the run began).".into(),
                params: vec![ParamSpec::required("is", ParamType::Event, "The event kind, as monitors post it (`hit_board`, `contact_z`).")],
            },
            Factory::Condition(Box::new(build_event)),
        )
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventConfig {
    is: String,
}

fn build_event(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Condition>, BuildError> {
    let c: EventConfig =
        ron::from_str(config).map_err(|e| BuildError::new(format!("bad parameters: {e}")))?;
    Ok(Box::new(EventSeen {
        kind: ctx.blackboard.event_kind(&c.is),
    }))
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
