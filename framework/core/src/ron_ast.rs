//! A RON reader that keeps where every value came from.
//!
//! serde stops at the first error and forgets positions once a value is parsed, but validation must
//! report *every* problem of a tree file with its line and column. So tree files are read into this
//! small syntax tree first, each value with its [`Span`]; the tree decoder then walks it and collects
//! all errors at once. The accepted language is RON as the `ron` crate reads it: named and anonymous
//! tuples and structs, lists, maps, strings (with escapes and raw strings), numbers, booleans,
//! identifiers, `//` and `/* */` comments, trailing commas.

use std::fmt;

/// A position in a source text (1-based line and column, in characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pos {
    /// Line, from 1.
    pub line: u32,
    /// Column, from 1.
    pub col: u32,
}

impl Default for Pos {
    /// The start of a file, where problems of the file as a whole are reported.
    fn default() -> Self {
        Pos { line: 1, col: 1 }
    }
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// Where a value starts and ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// First character.
    pub start: Pos,
    /// Just past the last character.
    pub end: Pos,
}

/// A RON value with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The value.
    pub value: Ron,
    /// Where it is.
    pub span: Span,
}

/// A name with its span (a struct name, a field name).
#[derive(Debug, Clone, PartialEq)]
pub struct Name {
    /// The name.
    pub text: String,
    /// Where it is.
    pub span: Span,
}

/// One entry of a tuple or struct: positional, or `name: value`.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// A positional entry.
    Positional(Node),
    /// A named entry.
    Named(Name, Node),
}

/// A RON value.
#[derive(Debug, Clone, PartialEq)]
pub enum Ron {
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// `true` or `false`.
    Bool(bool),
    /// A string literal.
    Str(String),
    /// A bare identifier (`knife`, `All`, `None`).
    Ident(String),
    /// `[a, b, …]`.
    List(Vec<Node>),
    /// `{k: v, …}`.
    Map(Vec<(Node, Node)>),
    /// `Name(…)` or `(…)`.
    Tuple {
        /// The name before the parenthesis, if any.
        name: Option<Name>,
        /// The entries.
        fields: Vec<Field>,
    },
}

impl Ron {
    /// What kind of value this is, for messages.
    pub fn describe(&self) -> String {
        match self {
            Ron::Int(v) => format!("the integer {v}"),
            Ron::Float(v) => format!("the number {v}"),
            Ron::Bool(v) => format!("`{v}`"),
            Ron::Str(s) => format!("the string {s:?}"),
            Ron::Ident(s) => format!("`{s}`"),
            Ron::List(_) => "a list".into(),
            Ron::Map(_) => "a map".into(),
            Ron::Tuple { name: Some(n), .. } => format!("`{}(…)`", n.text),
            Ron::Tuple { name: None, .. } => "a tuple".into(),
        }
    }
}

/// A syntax error.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    /// Where.
    pub pos: Pos,
    /// What.
    pub message: String,
}

/// Parses one RON value (the whole text).
pub fn parse(text: &str) -> Result<Node, SyntaxError> {
    let mut p = Parser {
        chars: text.chars().collect(),
        i: 0,
        line: 1,
        col: 1,
        values: 0,
    };
    p.skip_ws()?;
    let node = p.value(0)?;
    p.skip_ws()?;
    if p.i < p.chars.len() {
        return Err(p.err("unexpected text after the end of the value"));
    }
    Ok(node)
}

/// Deepest nesting accepted: deeper input is refused rather than overflowing the stack.
const MAX_DEPTH: usize = 256;

/// Most values one file may hold (numbers, strings, names, lists, structs, each counted once): a
/// tree or setup file holds a few hundred; a file of millions is refused before it is decoded.
pub const MAX_VALUES: usize = 500_000;

struct Parser {
    chars: Vec<char>,
    i: usize,
    line: u32,
    col: u32,
    values: usize,
}

impl Parser {
    fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            col: self.col,
        }
    }

    fn err(&self, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            pos: self.pos(),
            message: message.into(),
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.i).copied()
    }

    fn peek_at(&self, k: usize) -> Option<char> {
        self.chars.get(self.i + k).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.i += 1;
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match (self.peek(), self.peek_at(1)) {
                (Some(c), _) if c.is_whitespace() => {
                    self.bump();
                }
                (Some('/'), Some('/')) => {
                    while let Some(c) = self.peek() {
                        if c == '\n' {
                            break;
                        }
                        self.bump();
                    }
                }
                (Some('/'), Some('*')) => {
                    let start = self.pos();
                    self.bump();
                    self.bump();
                    let mut depth = 1;
                    while depth > 0 {
                        match (self.peek(), self.peek_at(1)) {
                            (None, _) => {
                                return Err(SyntaxError {
                                    pos: start,
                                    message: "this block comment is never closed".into(),
                                });
                            }
                            (Some('*'), Some('/')) => {
                                self.bump();
                                self.bump();
                                depth -= 1;
                            }
                            (Some('/'), Some('*')) => {
                                self.bump();
                                self.bump();
                                depth += 1;
                            }
                            _ => {
                                self.bump();
                            }
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn expect(&mut self, c: char, what: &str) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        if self.peek() == Some(c) {
            self.bump();
            Ok(())
        } else {
            Err(self.err(format!("expected {what}, found {}", self.found())))
        }
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the file".into(),
            Some(c) => format!("`{c}`"),
        }
    }

    fn value(&mut self, depth: usize) -> Result<Node, SyntaxError> {
        if depth > MAX_DEPTH {
            return Err(self.err(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        self.values += 1;
        if self.values > MAX_VALUES {
            return Err(self.err(format!("the file holds more than {MAX_VALUES} values")));
        }
        self.skip_ws()?;
        let start = self.pos();
        let value = match self.peek() {
            None => return Err(self.err("expected a value, found the end of the file")),
            Some('"') => Ron::Str(self.string()?),
            Some('r') if matches!(self.peek_at(1), Some('"') | Some('#')) => {
                Ron::Str(self.raw_string()?)
            }
            Some('[') => {
                self.bump();
                let mut items = Vec::new();
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(']') {
                        self.bump();
                        break;
                    }
                    items.push(self.value(depth + 1)?);
                    self.skip_ws()?;
                    match self.peek() {
                        Some(',') => {
                            self.bump();
                        }
                        Some(']') => {}
                        _ => {
                            return Err(
                                self.err(format!("expected `,` or `]`, found {}", self.found()))
                            );
                        }
                    }
                }
                Ron::List(items)
            }
            Some('{') => {
                self.bump();
                let mut entries = Vec::new();
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some('}') {
                        self.bump();
                        break;
                    }
                    let key = self.value(depth + 1)?;
                    self.expect(':', "`:` after a map key")?;
                    let v = self.value(depth + 1)?;
                    entries.push((key, v));
                    self.skip_ws()?;
                    match self.peek() {
                        Some(',') => {
                            self.bump();
                        }
                        Some('}') => {}
                        _ => {
                            return Err(
                                self.err(format!("expected `,` or `}}`, found {}", self.found()))
                            );
                        }
                    }
                }
                Ron::Map(entries)
            }
            Some('(') => {
                let fields = self.fields(depth)?;
                Ron::Tuple { name: None, fields }
            }
            Some(c) if c == '-' || c == '+' || c == '.' || c.is_ascii_digit() => self.number()?,
            Some(c) if c.is_alphabetic() || c == '_' => {
                let ident = self.ident();
                let ident_span = Span {
                    start,
                    end: self.pos(),
                };
                // A name directly followed by `(` (spaces allowed) opens a named tuple or struct.
                let save = (self.i, self.line, self.col);
                self.skip_ws()?;
                if self.peek() == Some('(') {
                    let fields = self.fields(depth)?;
                    Ron::Tuple {
                        name: Some(Name {
                            text: ident,
                            span: ident_span,
                        }),
                        fields,
                    }
                } else {
                    (self.i, self.line, self.col) = save;
                    match ident.as_str() {
                        "true" => Ron::Bool(true),
                        "false" => Ron::Bool(false),
                        "inf" => Ron::Float(f64::INFINITY),
                        "NaN" => Ron::Float(f64::NAN),
                        _ => Ron::Ident(ident),
                    }
                }
            }
            Some(c) => return Err(self.err(format!("expected a value, found `{c}`"))),
        };
        Ok(Node {
            value,
            span: Span {
                start,
                end: self.pos(),
            },
        })
    }

    fn fields(&mut self, depth: usize) -> Result<Vec<Field>, SyntaxError> {
        self.expect('(', "`(`")?;
        let mut fields = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(')') {
                self.bump();
                return Ok(fields);
            }
            // `name:` (but not `name::`) makes a named field.
            let save = (self.i, self.line, self.col);
            let mut named = None;
            if self.peek().is_some_and(|c| c.is_alphabetic() || c == '_') {
                let start = self.pos();
                let ident = self.ident();
                let span = Span {
                    start,
                    end: self.pos(),
                };
                self.skip_ws()?;
                if self.peek() == Some(':') && self.peek_at(1) != Some(':') {
                    self.bump();
                    named = Some(Name { text: ident, span });
                } else {
                    (self.i, self.line, self.col) = save;
                }
            }
            let v = self.value(depth + 1)?;
            fields.push(match named {
                Some(n) => Field::Named(n, v),
                None => Field::Positional(v),
            });
            self.skip_ws()?;
            match self.peek() {
                Some(',') => {
                    self.bump();
                }
                Some(')') => {}
                _ => return Err(self.err(format!("expected `,` or `)`, found {}", self.found()))),
            }
        }
    }

    fn ident(&mut self) -> String {
        let mut s = String::new();
        while let Some(c) = self.peek() {
            if c.is_alphanumeric() || c == '_' {
                s.push(c);
                self.bump();
            } else {
                break;
            }
        }
        s
    }

    fn number(&mut self) -> Result<Ron, SyntaxError> {
        let start = self.pos();
        let mut s = String::new();
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+' | '_') {
                // A sign is part of the number only at its start or right after an exponent.
                if matches!(c, '-' | '+') && !(s.is_empty() || s.ends_with(['e', 'E'])) {
                    break;
                }
                if c != '_' {
                    s.push(c);
                }
                self.bump();
            } else {
                break;
            }
        }
        let bad = || SyntaxError {
            pos: start,
            message: format!("`{s}` is not a number"),
        };
        if s == "inf" || s == "-inf" || s == "+inf" {
            return Ok(Ron::Float(if s.starts_with('-') {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }));
        }
        let is_float = s.contains(['.', 'e', 'E']);
        if is_float {
            s.parse::<f64>().map(Ron::Float).map_err(|_| bad())
        } else {
            s.parse::<i64>().map(Ron::Int).map_err(|_| bad())
        }
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos();
        self.bump();
        let mut s = String::new();
        loop {
            match self.bump() {
                None => {
                    return Err(SyntaxError {
                        pos: start,
                        message: "this string is never closed".into(),
                    });
                }
                Some('"') => return Ok(s),
                Some('\\') => {
                    let esc_pos = self.pos();
                    match self.bump() {
                        Some('n') => s.push('\n'),
                        Some('t') => s.push('\t'),
                        Some('r') => s.push('\r'),
                        Some('0') => s.push('\0'),
                        Some('\\') => s.push('\\'),
                        Some('"') => s.push('"'),
                        Some('\'') => s.push('\''),
                        Some('u') => {
                            self.expect('{', "`{` after `\\u`")?;
                            let mut hex = String::new();
                            while let Some(c) = self.peek() {
                                if c == '}' {
                                    break;
                                }
                                hex.push(c);
                                self.bump();
                            }
                            self.expect('}', "`}`")?;
                            let c = u32::from_str_radix(&hex, 16)
                                .ok()
                                .and_then(char::from_u32)
                                .ok_or(SyntaxError {
                                    pos: esc_pos,
                                    message: format!("bad unicode escape `{hex}`"),
                                })?;
                            s.push(c);
                        }
                        _ => {
                            return Err(SyntaxError {
                                pos: esc_pos,
                                message: "unknown escape in string".into(),
                            });
                        }
                    }
                }
                Some(c) => s.push(c),
            }
        }
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos();
        self.bump();
        let mut hashes = 0;
        while self.peek() == Some('#') {
            hashes += 1;
            self.bump();
        }
        if self.bump() != Some('"') {
            return Err(SyntaxError {
                pos: start,
                message: "malformed raw string".into(),
            });
        }
        let mut s = String::new();
        loop {
            match self.bump() {
                None => {
                    return Err(SyntaxError {
                        pos: start,
                        message: "this string is never closed".into(),
                    });
                }
                Some('"') if (0..hashes).all(|k| self.peek_at(k) == Some('#')) => {
                    for _ in 0..hashes {
                        self.bump();
                    }
                    return Ok(s);
                }
                Some(c) => s.push(c),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_named_tuples_structs_lists_and_maps_with_positions() {
        let text = "Tree(\n  params: {\"n\": 3},\n  root: Sequence([Skill(\"hold\", (arm: knife, v: -1.5e-2))]),\n)";
        let node = parse(text).expect("valid RON");
        let Ron::Tuple {
            name: Some(name),
            fields,
        } = &node.value
        else {
            panic!("expected Tree(...)")
        };
        assert_eq!(name.text, "Tree");
        assert_eq!(fields.len(), 2);
        let Field::Named(root_name, root) = &fields[1] else {
            panic!("expected root: …")
        };
        assert_eq!(root_name.text, "root");
        assert_eq!(root.span.start, Pos { line: 3, col: 9 });
        let Ron::Tuple { fields: seq, .. } = &root.value else {
            panic!("Sequence")
        };
        let Field::Positional(list) = &seq[0] else {
            panic!("list")
        };
        let Ron::List(items) = &list.value else {
            panic!("list")
        };
        let Ron::Tuple { fields: skill, .. } = &items[0].value else {
            panic!("Skill")
        };
        let Field::Positional(params) = &skill[1] else {
            panic!("params")
        };
        let Ron::Tuple {
            name: None,
            fields: p,
        } = &params.value
        else {
            panic!("params tuple")
        };
        let Field::Named(_, v) = &p[1] else {
            panic!("v")
        };
        assert_eq!(v.value, Ron::Float(-0.015));
        let Field::Named(_, arm) = &p[0] else {
            panic!("arm")
        };
        assert_eq!(arm.value, Ron::Ident("knife".into()));
    }

    #[test]
    fn syntax_errors_point_at_the_problem() {
        let err = parse("Sequence([\n  Wait(1.0)\n  Wait(2.0)])").expect_err("missing comma");
        assert_eq!(err.pos, Pos { line: 3, col: 3 });
        assert!(
            err.message.contains("expected `,` or `]`"),
            "{}",
            err.message
        );
        let err = parse("\"abc").expect_err("open string");
        assert_eq!(err.pos, Pos { line: 1, col: 1 });
        let err = parse("(a: 1.2.3)").expect_err("bad number");
        assert!(err.message.contains("not a number"));
    }

    #[test]
    fn comments_raw_strings_and_trailing_commas() {
        let node = parse("/* a /* nested */ comment */ [r#\"x\"y\"#, // end\n 2,]").expect("valid");
        assert_eq!(
            node.value,
            Ron::List(vec![
                Node {
                    value: Ron::Str("x\"y".into()),
                    span: Span {
                        start: Pos { line: 1, col: 31 },
                        end: Pos { line: 1, col: 39 }
                    }
                },
                Node {
                    value: Ron::Int(2),
                    span: Span {
                        start: Pos { line: 2, col: 2 },
                        end: Pos { line: 2, col: 3 }
                    }
                },
            ])
        );
    }

    #[test]
    fn refuses_absurd_nesting_without_overflowing() {
        let deep = "[".repeat(10_000);
        let err = parse(&deep).expect_err("too deep");
        assert!(err.message.contains("nesting deeper"));
    }
}
