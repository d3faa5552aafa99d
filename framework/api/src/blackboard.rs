//! The typed blackboard: what nodes and monitors share during a run.
//!
//! Keys are declared with a type when a tree is built, so a type conflict between two nodes is a load
//! error, not a surprise mid-run. Nodes keep the [`KeyId`] they were given and read and write through
//! it, so a tick does no string lookup. Events (contact detected, slice done) are a separate,
//! append-only log with interned kinds.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The type of a blackboard value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueType {
    /// `true` or `false`.
    Bool,
    /// A real number (counts are numbers too).
    Number,
    /// A string (a food's name, a label).
    Text,
    /// A vector of numbers.
    Vector,
    /// A rigid pose.
    Pose,
    /// Class probabilities of a classifier.
    Classes,
}

impl ValueType {
    /// The type's name as messages print it.
    pub fn name(self) -> &'static str {
        match self {
            ValueType::Bool => "bool",
            ValueType::Number => "number",
            ValueType::Text => "text",
            ValueType::Vector => "vector",
            ValueType::Pose => "pose",
            ValueType::Classes => "classes",
        }
    }
}

/// Class probabilities, as a learned monitor writes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassProbabilities {
    /// Class names, in the model's output order.
    pub labels: Vec<String>,
    /// One probability per label.
    pub p: Vec<f64>,
}

impl ClassProbabilities {
    /// The most probable class and its probability.
    pub fn argmax(&self) -> Option<(&str, f64)> {
        self.p
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .and_then(|(i, p)| self.labels.get(i).map(|l| (l.as_str(), *p)))
    }
}

/// A blackboard value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// A boolean.
    Bool(bool),
    /// A number.
    Number(f64),
    /// A string.
    Text(String),
    /// A vector of numbers.
    Vector(Vec<f64>),
    /// A rigid pose.
    Pose(Isometry3<f64>),
    /// Class probabilities.
    Classes(ClassProbabilities),
}

impl Value {
    /// The value's type.
    pub fn value_type(&self) -> ValueType {
        match self {
            Value::Bool(_) => ValueType::Bool,
            Value::Number(_) => ValueType::Number,
            Value::Text(_) => ValueType::Text,
            Value::Vector(_) => ValueType::Vector,
            Value::Pose(_) => ValueType::Pose,
            Value::Classes(_) => ValueType::Classes,
        }
    }
}

/// A declared blackboard key, valid for the blackboard that issued it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KeyId(pub u32);

/// An interned event kind (`hit_board`, `contact_z`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EventKind(pub u32);

/// One detected event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// What happened.
    pub kind: EventKind,
    /// When (s, backend clock).
    pub t: f64,
    /// Who posted it: an index into [`Blackboard::source_name`].
    pub source: u32,
}

/// Why a blackboard access was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BlackboardError {
    /// A key was declared or written with a type other than its first declaration.
    #[error("blackboard key `{key}` was declared as {declared} and is now used as {used}")]
    TypeConflict {
        /// The key.
        key: String,
        /// Its declared type.
        declared: &'static str,
        /// The type of the conflicting use.
        used: &'static str,
    },
    /// A key id that this blackboard did not issue.
    #[error("unknown blackboard key id {0}")]
    UnknownKey(u32),
}

/// The blackboard of one run.
#[derive(Debug, Clone, Default)]
pub struct Blackboard {
    names: Vec<String>,
    types: Vec<ValueType>,
    values: Vec<Option<Value>>,
    versions: Vec<u64>,
    index: HashMap<String, KeyId>,
    changed: Vec<KeyId>,
    event_names: Vec<String>,
    event_index: HashMap<String, EventKind>,
    sources: Vec<String>,
    events: Vec<Event>,
    last_event: Vec<f64>,
}

impl Blackboard {
    /// An empty blackboard.
    pub fn new() -> Self {
        Self::default()
    }

    /// Declares `name` with type `ty`, or returns its id if it already has that type.
    pub fn declare(&mut self, name: &str, ty: ValueType) -> Result<KeyId, BlackboardError> {
        if let Some(&id) = self.index.get(name) {
            let declared = self.types[id.0 as usize];
            if declared != ty {
                return Err(BlackboardError::TypeConflict {
                    key: name.to_string(),
                    declared: declared.name(),
                    used: ty.name(),
                });
            }
            return Ok(id);
        }
        let id = KeyId(self.names.len() as u32);
        self.names.push(name.to_string());
        self.types.push(ty);
        self.values.push(None);
        self.versions.push(0);
        self.index.insert(name.to_string(), id);
        Ok(id)
    }

    /// The id of a declared key.
    pub fn key(&self, name: &str) -> Option<KeyId> {
        self.index.get(name).copied()
    }

    /// Every declared key name, in declaration order.
    pub fn key_names(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(String::as_str)
    }

    /// The name of a key.
    pub fn name(&self, key: KeyId) -> &str {
        self.names
            .get(key.0 as usize)
            .map(String::as_str)
            .unwrap_or("?")
    }

    /// The declared type of a key.
    pub fn value_type(&self, key: KeyId) -> Option<ValueType> {
        self.types.get(key.0 as usize).copied()
    }

    /// The current value of a key (`None` until something writes it).
    pub fn get(&self, key: KeyId) -> Option<&Value> {
        self.values.get(key.0 as usize).and_then(Option::as_ref)
    }

    /// How many times the value of a key has changed (0 while nothing has written it): a reader that
    /// remembers it can tell whether the value changed since it last looked.
    pub fn version(&self, key: KeyId) -> u64 {
        self.versions.get(key.0 as usize).copied().unwrap_or(0)
    }

    /// The current value of a number key.
    pub fn number(&self, key: KeyId) -> Option<f64> {
        match self.get(key) {
            Some(Value::Number(v)) => Some(*v),
            _ => None,
        }
    }

    /// The current value of a text key.
    pub fn text(&self, key: KeyId) -> Option<&str> {
        match self.get(key) {
            Some(Value::Text(v)) => Some(v),
            _ => None,
        }
    }

    /// Writes a key; the value must have the key's declared type.
    pub fn set(&mut self, key: KeyId, value: Value) -> Result<(), BlackboardError> {
        let i = key.0 as usize;
        let declared = *self
            .types
            .get(i)
            .ok_or(BlackboardError::UnknownKey(key.0))?;
        if declared != value.value_type() {
            return Err(BlackboardError::TypeConflict {
                key: self.names[i].clone(),
                declared: declared.name(),
                used: value.value_type().name(),
            });
        }
        if self.values[i].as_ref() != Some(&value) {
            self.values[i] = Some(value);
            self.versions[i] += 1;
            self.changed.push(key);
        }
        Ok(())
    }

    /// Keys written since the last call, oldest first (for the recorder).
    pub fn take_changed(&mut self, out: &mut Vec<KeyId>) {
        out.clear();
        out.append(&mut self.changed);
    }

    /// Interns an event kind.
    pub fn event_kind(&mut self, name: &str) -> EventKind {
        if let Some(&k) = self.event_index.get(name) {
            return k;
        }
        let k = EventKind(self.event_names.len() as u32);
        self.event_names.push(name.to_string());
        self.event_index.insert(name.to_string(), k);
        self.last_event.push(f64::NEG_INFINITY);
        k
    }

    /// The kind of an event name, if interned.
    pub fn find_event_kind(&self, name: &str) -> Option<EventKind> {
        self.event_index.get(name).copied()
    }

    /// Every interned event name.
    pub fn event_names(&self) -> impl Iterator<Item = &str> {
        self.event_names.iter().map(String::as_str)
    }

    /// The name of an event kind.
    pub fn event_name(&self, kind: EventKind) -> &str {
        self.event_names
            .get(kind.0 as usize)
            .map(String::as_str)
            .unwrap_or("?")
    }

    /// Registers a source of events (a monitor) and returns its index.
    pub fn add_source(&mut self, name: &str) -> u32 {
        self.sources.push(name.to_string());
        (self.sources.len() - 1) as u32
    }

    /// The name of an event source.
    pub fn source_name(&self, source: u32) -> &str {
        self.sources
            .get(source as usize)
            .map(String::as_str)
            .unwrap_or("tree")
    }

    /// Appends an event to the log.
    pub fn post_event(&mut self, kind: EventKind, t: f64, source: u32) {
        self.events.push(Event { kind, t, source });
        // An event stamped earlier than one already seen (or not at all) must not hide the later one.
        if let Some(last) = self.last_event.get_mut(kind.0 as usize)
            && t.is_finite()
        {
            *last = last.max(t);
        }
    }

    /// Time of the latest event of `kind`, if any.
    pub fn last_event(&self, kind: EventKind) -> Option<f64> {
        self.last_event
            .get(kind.0 as usize)
            .copied()
            .filter(|t| t.is_finite())
    }

    /// Whether an event of `kind` happened at or after `since`.
    pub fn event_since(&self, kind: EventKind, since: f64) -> bool {
        self.last_event(kind).is_some_and(|t| t >= since)
    }

    /// Every event so far, oldest first.
    pub fn events(&self) -> &[Event] {
        &self.events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_keeps_its_first_type() {
        let mut bb = Blackboard::new();
        let k = bb
            .declare("food", ValueType::Text)
            .expect("first declaration");
        assert_eq!(bb.declare("food", ValueType::Text), Ok(k));
        assert!(matches!(
            bb.declare("food", ValueType::Number),
            Err(BlackboardError::TypeConflict { .. })
        ));
        assert!(bb.set(k, Value::Number(1.0)).is_err());
        bb.set(k, Value::Text("tofu".into())).expect("same type");
        assert_eq!(bb.text(k), Some("tofu"));
    }

    #[test]
    fn only_real_changes_are_reported() {
        let mut bb = Blackboard::new();
        let k = bb.declare("n", ValueType::Number).expect("declare");
        bb.set(k, Value::Number(1.0)).expect("set");
        bb.set(k, Value::Number(1.0)).expect("set");
        let mut changed = Vec::new();
        bb.take_changed(&mut changed);
        assert_eq!(changed, vec![k]);
        bb.take_changed(&mut changed);
        assert!(changed.is_empty());
    }

    #[test]
    fn events_are_found_since_a_time() {
        let mut bb = Blackboard::new();
        let hit = bb.event_kind("hit_board");
        assert!(!bb.event_since(hit, 0.0));
        let src = bb.add_source("force");
        bb.post_event(hit, 1.5, src);
        assert!(bb.event_since(hit, 1.0));
        assert!(bb.event_since(hit, 1.5));
        assert!(!bb.event_since(hit, 1.6));
        assert_eq!(bb.source_name(src), "force");
    }
}
