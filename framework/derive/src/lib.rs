//! `#[derive(NodeParams)]`: a node's parameters declared once, as the struct serde parses them into.
//!
//! The derive implements `sous_api::NodeParams::schema` from the struct's fields, in declaration
//! order: the parameter's name is the field's (or its `#[serde(rename = "…")]`), its documentation
//! the field's doc comment, its type inferred from the Rust type, and its default, range and example
//! come from a `#[param(…)]` attribute. The framework validates a tree against that schema, fills in
//! every default, and hands the node RON text that serde parses into the same struct, so a default
//! lives in one place and cannot drift from the parsing.
//!
//! ```
//! use serde::Deserialize;
//! use sous_api::{Literal, NodeParams, ParamType};
//! use sous_derive::NodeParams;
//!
//! #[derive(Debug, Deserialize, NodeParams)]
//! #[serde(deny_unknown_fields)]
//! struct Params {
//!     /// The arm to move.
//!     #[param(arm, default = "knife")]
//!     arm: String,
//!     /// Direction of motion, world frame.
//!     #[param(example = (0.0, 0.0, -1.0))]
//!     direction: (f64, f64, f64),
//!     /// Speed of the target (m/s).
//!     #[param(default = 0.02, min = 1e-4, max = 0.25)]
//!     speed: f64,
//!     /// Blackboard key where the pose at contact is stored.
//!     #[param(key)]
//!     #[serde(default)]
//!     store: Option<String>,
//! }
//!
//! let schema = Params::schema();
//! assert_eq!(schema[0].ty, ParamType::Arm);
//! assert_eq!(schema[0].default, Some(Literal::Text("knife".into())));
//! assert_eq!(schema[1].ty, ParamType::Vector(3));
//! assert!(schema[1].default.is_none() && !schema[1].optional);
//! assert_eq!(schema[2].ty, ParamType::range(1e-4, 0.25));
//! assert!(schema[3].optional && schema[3].default.is_none());
//! ```
//!
//! Types:
//!
//! | Rust type | parameter type |
//! |---|---|
//! | `f64`, `f32` | number (`min`, `max` bound it) |
//! | `i8` … `i64`, `isize`, `u8` … `u64`, `usize` | integer (`min`, `max`; unsigned types are ≥ 0 unless `min` says more) |
//! | `bool` | bool |
//! | `String` | text, or with `arm`, `key`, `event`, `path` or `choice("a", "b")` that kind of name |
//! | `PathBuf` | path |
//! | `(f64, f64, f64)`, `[f64; N]` | N numbers |
//! | `Option<T>` | the type of `T`, and the parameter may be left out (no default) |
//!
//! A field with neither a `default` nor an `Option` type is required; give it an `example`, a value
//! that builds on the scripted backend, so that the test building every registered node from its
//! schema alone can build it. A default or example is a literal (a number, an integer, `true` or
//! `false`, a string, a tuple `(x, y, z)` or an array `[x; N]` of numbers) or a constant of the
//! parameter's Rust type (`f64`, `i64`, `bool`, `&str`). An integer literal is a number where the
//! field is a float.
//!
//! Refused at compile time: a field without a doc comment (`sous nodes` shows it), a default on an
//! `Option` field, a literal of the wrong type or out of its range, a choice default that is not one of
//! the choices, and serde attributes that would make serde read other names or other defaults than the
//! schema says (`rename_all`, `default = "…"`, `flatten`). For instance:
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct Undocumented {
//!     #[param(default = 1.0)]
//!     speed: f64, // error: parameter `speed` needs a doc comment
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct DefaultOnOption {
//!     /// How long (s).
//!     #[param(default = 1.0)] // error: an `Option` field has no default
//!     duration: Option<f64>,
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct WrongType {
//!     /// Succeed after this many strokes.
//!     #[param(default = 0.5)] // error: expected an integer
//!     strokes: u32,
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct OutOfRange {
//!     /// Speed (m/s).
//!     #[param(default = 0.5, max = 0.25)] // error: the default is out of the parameter's range
//!     speed: f64,
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct NotAChoice {
//!     /// Axes of the offset.
//!     #[param(choice("world", "tool"), default = "base")] // error: must be one of world, tool
//!     frame: String,
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct SecondDefault {
//!     /// The arm.
//!     #[serde(default = "knife")] // error: a parameter's default lives in the schema
//!     arm: String,
//! }
//! # fn knife() -> String { "knife".into() }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct KindOnANumber {
//!     /// The arm.
//!     #[param(arm)] // error: the field must be a String
//!     arm: f64,
//! }
//! ```
//!
//! ```compile_fail
//! # use serde::Deserialize; use sous_derive::NodeParams;
//! #[derive(Deserialize, NodeParams)]
//! struct WrongLength {
//!     /// Stiffness (N/m).
//!     #[param(default = (1.0, 2.0))] // error: expected 3 numbers, found 2
//!     stiffness: (f64, f64, f64),
//! }
//! ```

use proc_macro::TokenStream;
use proc_macro2::{Literal as TokenLiteral, Span, TokenStream as TokenStream2};
use quote::quote;
use syn::ext::IdentExt;
use syn::meta::ParseNestedMeta;
use syn::parse::ParseStream;
use syn::punctuated::Punctuated;
use syn::spanned::Spanned;
use syn::{
    Attribute, Data, DeriveInput, Error, Expr, ExprLit, ExprUnary, Field, Fields, GenericArgument,
    Lit, LitInt, LitStr, Meta, PathArguments, Token, Type, UnOp, bracketed, parenthesized,
};

/// Derives `sous_api::NodeParams` for a struct with named fields; see the crate documentation.
#[proc_macro_derive(NodeParams, attributes(param))]
pub fn derive_node_params(input: TokenStream) -> TokenStream {
    let input = syn::parse_macro_input!(input as DeriveInput);
    expand(&input)
        .unwrap_or_else(Error::into_compile_error)
        .into()
}

fn expand(input: &DeriveInput) -> syn::Result<TokenStream2> {
    check_container(&input.attrs)?;
    let fields = match &input.data {
        Data::Struct(s) => match &s.fields {
            Fields::Named(named) => &named.named,
            Fields::Unit => return Ok(emit(input, &[])),
            Fields::Unnamed(_) => {
                return Err(Error::new_spanned(
                    &input.ident,
                    "NodeParams needs named fields: each field is a parameter",
                ));
            }
        },
        _ => {
            return Err(Error::new_spanned(
                &input.ident,
                "NodeParams is derived for a struct whose fields are the parameters",
            ));
        }
    };
    let mut errors: Option<Error> = None;
    let mut specs = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for field in fields {
        match field_spec(field) {
            Ok(Some((name, tokens))) => {
                if names.contains(&name) {
                    push_error(
                        &mut errors,
                        Error::new_spanned(field, format!("two parameters are called `{name}`")),
                    );
                }
                names.push(name);
                specs.push(tokens);
            }
            Ok(None) => {}
            Err(e) => push_error(&mut errors, e),
        }
    }
    match errors {
        Some(e) => Err(e),
        None => Ok(emit(input, &specs)),
    }
}

fn push_error(errors: &mut Option<Error>, e: Error) {
    match errors {
        Some(all) => all.combine(e),
        None => *errors = Some(e),
    }
}

fn emit(input: &DeriveInput, specs: &[TokenStream2]) -> TokenStream2 {
    let name = &input.ident;
    let (impl_generics, ty_generics, where_clause) = input.generics.split_for_impl();
    quote! {
        #[automatically_derived]
        impl #impl_generics ::sous_api::NodeParams for #name #ty_generics #where_clause {
            fn schema() -> ::std::vec::Vec<::sous_api::ParamSpec> {
                ::std::vec![#(#specs),*]
            }
        }
    }
}

/// The parameter type a Rust type maps to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Base {
    Number,
    Integer { unsigned: bool },
    Bool,
    Text,
    PathBuf,
    Vector(usize),
}

/// A string parameter's kind, from `#[param(arm)]` and the like.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Kind {
    Arm,
    Key,
    Event,
    Path,
    Choice(Vec<String>),
}

/// A value written in an attribute.
enum Value {
    /// A number literal; `int` when it was written as an integer.
    Num {
        value: f64,
        int: Option<i128>,
        span: Span,
    },
    Bool(bool, Span),
    Str(String, Span),
    /// `(a, b, c)` or `[a, b, c]`.
    Vector(Vec<Value>, Span),
    /// `[a; n]`.
    Repeat(Box<Value>, usize, Span),
    /// Anything else: a constant, type-checked by the compiler.
    Expr(Box<Expr>),
}

impl Value {
    fn span(&self) -> Span {
        match self {
            Value::Num { span, .. }
            | Value::Bool(_, span)
            | Value::Str(_, span)
            | Value::Vector(_, span)
            | Value::Repeat(_, _, span) => *span,
            Value::Expr(e) => e.span(),
        }
    }
}

#[derive(Default)]
struct ParamAttrs {
    default: Option<Value>,
    example: Option<Value>,
    min: Option<Value>,
    max: Option<Value>,
    kind: Option<(Kind, Span)>,
}

#[derive(Default)]
struct SerdeField {
    rename: Option<String>,
    skip: bool,
    /// Where a bare `#[serde(default)]` is.
    default: Option<Span>,
}

fn field_spec(field: &Field) -> syn::Result<Option<(String, TokenStream2)>> {
    let Some(ident) = &field.ident else {
        return Err(Error::new_spanned(field, "a parameter field needs a name"));
    };
    let serde = serde_field(&field.attrs)?;
    if serde.skip {
        return Ok(None);
    }
    let name = serde.rename.unwrap_or_else(|| ident.unraw().to_string());
    let attrs = param_attrs(&field.attrs)?;
    let doc = doc_of(&field.attrs);
    if doc.is_empty() {
        return Err(Error::new_spanned(
            ident,
            format!(
                "parameter `{name}` needs a doc comment (`/// …`, one sentence with the unit): `sous nodes` shows it"
            ),
        ));
    }
    let (base, optional) = classify(&field.ty).ok_or_else(|| {
        Error::new_spanned(
            &field.ty,
            "cannot infer a parameter type from this Rust type; use f64, an integer, bool, String, \
             PathBuf, a tuple or array of f64, or an Option of one of them",
        )
    })?;
    if let Some((kind, span)) = &attrs.kind {
        let fits = match base {
            Base::Text => true,
            Base::PathBuf => *kind == Kind::Path,
            _ => false,
        };
        if !fits {
            return Err(Error::new(
                *span,
                "`arm`, `key`, `event`, `path` and `choice(…)` are kinds of string parameter: the field must be a String",
            ));
        }
    }
    let kind = attrs.kind.as_ref().map(|(k, _)| k);
    if optional && let Some(d) = &attrs.default {
        return Err(Error::new(
            d.span(),
            "an `Option` field has no default: it may be left out and the node then gets `None`; \
             give the field its plain type to give it a default",
        ));
    }
    if !optional && let Some(span) = serde.default {
        return Err(Error::new(
            span,
            "a parameter's default lives in the schema: write `#[param(default = …)]`, the \
             framework fills it in before serde sees the parameters",
        ));
    }
    let ty = param_type(base, kind, &attrs)?;
    let name_lit = LitStr::new(&name, ident.span());
    let doc_lit = LitStr::new(&doc, ident.span());
    let mut spec = match &attrs.default {
        Some(d) => {
            let d = literal(base, kind, &attrs, d, "default")?;
            quote!(::sous_api::ParamSpec::optional(#name_lit, #ty, #d, #doc_lit))
        }
        None if optional => quote!(::sous_api::ParamSpec::omittable(#name_lit, #ty, #doc_lit)),
        None => quote!(::sous_api::ParamSpec::required(#name_lit, #ty, #doc_lit)),
    };
    if let Some(e) = &attrs.example {
        let e = literal(base, kind, &attrs, e, "example")?;
        spec = quote!(#spec.with_example(#e));
    }
    Ok(Some((name, spec)))
}

/// The field's doc comment, its lines joined by spaces.
fn doc_of(attrs: &[Attribute]) -> String {
    let lines: Vec<String> = attrs
        .iter()
        .filter(|a| a.path().is_ident("doc"))
        .filter_map(|a| match &a.meta {
            Meta::NameValue(nv) => match &nv.value {
                Expr::Lit(ExprLit {
                    lit: Lit::Str(s), ..
                }) => Some(s.value()),
                _ => None,
            },
            _ => None,
        })
        .collect();
    lines
        .iter()
        .flat_map(|l| l.lines())
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The parameter type of a Rust type, and whether it is an `Option`.
fn classify(ty: &Type) -> Option<(Base, bool)> {
    if let Type::Path(p) = unwrap_group(ty)
        && p.qself.is_none()
        && let Some(last) = p.path.segments.last()
        && last.ident == "Option"
    {
        let PathArguments::AngleBracketed(args) = &last.arguments else {
            return None;
        };
        let mut types = args.args.iter().filter_map(|a| match a {
            GenericArgument::Type(t) => Some(t),
            _ => None,
        });
        let inner = types.next()?;
        return base_of(inner).map(|b| (b, true));
    }
    base_of(ty).map(|b| (b, false))
}

fn unwrap_group(ty: &Type) -> &Type {
    match ty {
        Type::Group(g) => unwrap_group(&g.elem),
        Type::Paren(p) => unwrap_group(&p.elem),
        _ => ty,
    }
}

fn base_of(ty: &Type) -> Option<Base> {
    match unwrap_group(ty) {
        Type::Path(p) if p.qself.is_none() => {
            let last = p.path.segments.last()?;
            if !last.arguments.is_none() {
                return None;
            }
            Some(match last.ident.to_string().as_str() {
                "f64" | "f32" => Base::Number,
                "i8" | "i16" | "i32" | "i64" | "isize" => Base::Integer { unsigned: false },
                "u8" | "u16" | "u32" | "u64" | "usize" => Base::Integer { unsigned: true },
                "bool" => Base::Bool,
                "String" => Base::Text,
                "PathBuf" => Base::PathBuf,
                _ => return None,
            })
        }
        Type::Tuple(t) if !t.elems.is_empty() && t.elems.iter().all(is_float) => {
            Some(Base::Vector(t.elems.len()))
        }
        Type::Array(a) if is_float(&a.elem) => match &a.len {
            Expr::Lit(ExprLit {
                lit: Lit::Int(n), ..
            }) => n.base10_parse::<usize>().ok().map(Base::Vector),
            _ => None,
        },
        _ => None,
    }
}

fn is_float(ty: &Type) -> bool {
    base_of(ty) == Some(Base::Number)
}

fn param_attrs(attrs: &[Attribute]) -> syn::Result<ParamAttrs> {
    let mut out = ParamAttrs::default();
    for attr in attrs.iter().filter(|a| a.path().is_ident("param")) {
        attr.parse_nested_meta(|meta| {
            let once = |slot: &mut Option<Value>, meta: &ParseNestedMeta| -> syn::Result<()> {
                if slot.is_some() {
                    return Err(meta.error("given twice"));
                }
                *slot = Some(parse_value(meta.value()?)?);
                Ok(())
            };
            let key = meta
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            match key.as_str() {
                "default" => once(&mut out.default, &meta),
                "example" => once(&mut out.example, &meta),
                "min" => once(&mut out.min, &meta),
                "max" => once(&mut out.max, &meta),
                "arm" | "key" | "event" | "path" | "choice" => {
                    if out.kind.is_some() {
                        return Err(meta.error("a parameter has one kind"));
                    }
                    let kind = match key.as_str() {
                        "arm" => Kind::Arm,
                        "key" => Kind::Key,
                        "event" => Kind::Event,
                        "path" => Kind::Path,
                        _ => {
                            let content;
                            parenthesized!(content in meta.input);
                            let names =
                                Punctuated::<LitStr, Token![,]>::parse_terminated(&content)?;
                            let names: Vec<String> = names.iter().map(LitStr::value).collect();
                            if names.is_empty() {
                                return Err(meta.error("`choice` needs at least one name"));
                            }
                            for (i, n) in names.iter().enumerate() {
                                if names[..i].contains(n) {
                                    return Err(meta.error(format!("choice `{n}` is listed twice")));
                                }
                            }
                            Kind::Choice(names)
                        }
                    };
                    out.kind = Some((kind, meta.path.span()));
                    Ok(())
                }
                _ => Err(meta.error(
                    "unknown `param` option: expected `default = …`, `example = …`, `min = …`, \
                     `max = …`, `arm`, `key`, `event`, `path` or `choice(\"a\", \"b\")`",
                )),
            }
        })?;
    }
    Ok(out)
}

fn parse_value(input: ParseStream<'_>) -> syn::Result<Value> {
    if input.peek(syn::token::Paren) {
        let content;
        let paren = parenthesized!(content in input);
        let items = Punctuated::<Expr, Token![,]>::parse_terminated(&content)?;
        let items = items.into_iter().map(scalar).collect::<syn::Result<_>>()?;
        return Ok(Value::Vector(items, paren.span.join()));
    }
    if input.peek(syn::token::Bracket) {
        let content;
        let bracket = bracketed!(content in input);
        let first: Expr = content.parse()?;
        if content.peek(Token![;]) {
            content.parse::<Token![;]>()?;
            let n: LitInt = content.parse()?;
            return Ok(Value::Repeat(
                Box::new(scalar(first)?),
                n.base10_parse()?,
                bracket.span.join(),
            ));
        }
        let mut items = vec![scalar(first)?];
        while !content.is_empty() {
            content.parse::<Token![,]>()?;
            if content.is_empty() {
                break;
            }
            items.push(scalar(content.parse()?)?);
        }
        return Ok(Value::Vector(items, bracket.span.join()));
    }
    scalar(input.parse()?)
}

fn scalar(expr: Expr) -> syn::Result<Value> {
    let span = expr.span();
    let number = |lit: &Lit, negative: bool| -> syn::Result<Option<Value>> {
        let sign = if negative { -1.0 } else { 1.0 };
        Ok(match lit {
            Lit::Float(f) => Some(Value::Num {
                value: sign * f.base10_parse::<f64>()?,
                int: None,
                span,
            }),
            Lit::Int(i) => {
                let v = i.base10_parse::<i128>()?;
                let v = if negative { -v } else { v };
                Some(Value::Num {
                    value: v as f64,
                    int: Some(v),
                    span,
                })
            }
            _ => None,
        })
    };
    match &expr {
        Expr::Lit(ExprLit { lit, .. }) => {
            if let Some(v) = number(lit, false)? {
                return Ok(v);
            }
            match lit {
                Lit::Bool(b) => Ok(Value::Bool(b.value, span)),
                Lit::Str(s) => Ok(Value::Str(s.value(), span)),
                _ => Err(Error::new(
                    span,
                    "expected a number, an integer, a bool, a string or numbers in parentheses",
                )),
            }
        }
        Expr::Unary(ExprUnary {
            op: UnOp::Neg(_),
            expr: inner,
            ..
        }) => match &**inner {
            Expr::Lit(ExprLit { lit, .. }) => match number(lit, true)? {
                Some(v) => Ok(v),
                None => Err(Error::new(span, "only a number can be negative")),
            },
            _ => Ok(Value::Expr(Box::new(expr))),
        },
        _ => Ok(Value::Expr(Box::new(expr))),
    }
}

fn serde_field(attrs: &[Attribute]) -> syn::Result<SerdeField> {
    let mut out = SerdeField::default();
    for attr in attrs.iter().filter(|a| a.path().is_ident("serde")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("rename") {
                if meta.input.peek(Token![=]) {
                    let s: LitStr = meta.value()?.parse()?;
                    out.rename = Some(s.value());
                } else {
                    meta.parse_nested_meta(|inner| {
                        if inner.path.is_ident("deserialize") {
                            let s: LitStr = inner.value()?.parse()?;
                            out.rename = Some(s.value());
                            Ok(())
                        } else {
                            skip_meta(&inner)
                        }
                    })?;
                }
                Ok(())
            } else if meta.path.is_ident("skip") || meta.path.is_ident("skip_deserializing") {
                out.skip = true;
                Ok(())
            } else if meta.path.is_ident("flatten") {
                Err(meta.error(
                    "NodeParams cannot see into a flattened field (and serde's flatten does not \
                     work with deny_unknown_fields): write its parameters as fields",
                ))
            } else if meta.path.is_ident("default") {
                if meta.input.peek(Token![=]) {
                    return Err(meta.error(
                        "a parameter's default lives in the schema: write `#[param(default = …)]`, \
                         the framework fills it in before serde sees the parameters",
                    ));
                }
                out.default = Some(meta.path.span());
                Ok(())
            } else {
                skip_meta(&meta)
            }
        })?;
    }
    Ok(out)
}

fn check_container(attrs: &[Attribute]) -> syn::Result<()> {
    for attr in attrs.iter().filter(|a| a.path().is_ident("serde")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("rename_all") {
                Err(meta.error(
                    "NodeParams names each parameter after its field: rename a field with \
                     `#[serde(rename = \"…\")]` instead of `rename_all`",
                ))
            } else if meta.path.is_ident("default") {
                Err(meta.error(
                    "a parameter's default lives in the schema (`#[param(default = …)]`), not in \
                     the struct's Default",
                ))
            } else {
                skip_meta(&meta)
            }
        })?;
    }
    Ok(())
}

/// Consumes a serde option this derive does not look at.
fn skip_meta(meta: &ParseNestedMeta<'_>) -> syn::Result<()> {
    if meta.input.peek(Token![=]) {
        meta.value()?.parse::<Expr>()?;
    } else if meta.input.peek(syn::token::Paren) {
        let content;
        parenthesized!(content in meta.input);
        content.parse::<TokenStream2>()?;
    }
    Ok(())
}

/// The `ParamType` expression.
fn param_type(base: Base, kind: Option<&Kind>, attrs: &ParamAttrs) -> syn::Result<TokenStream2> {
    let bounded = matches!(base, Base::Number | Base::Integer { .. });
    if !bounded && let Some(v) = attrs.min.as_ref().or(attrs.max.as_ref()) {
        return Err(Error::new(
            v.span(),
            "`min` and `max` bound a number or an integer parameter",
        ));
    }
    Ok(match base {
        Base::Number => {
            let min = bound(attrs.min.as_ref(), number)?;
            let max = bound(attrs.max.as_ref(), number)?;
            check_order(attrs)?;
            quote!(::sous_api::ParamType::Number { min: #min, max: #max })
        }
        Base::Integer { unsigned } => {
            let min = match (&attrs.min, unsigned) {
                (None, true) => quote!(::core::option::Option::Some(0)),
                (m, _) => bound(m.as_ref(), integer)?,
            };
            let max = bound(attrs.max.as_ref(), integer)?;
            check_order(attrs)?;
            if unsigned
                && let Some(Value::Num { value, span, .. }) = &attrs.min
                && *value < 0.0
            {
                return Err(Error::new(*span, "an unsigned field cannot go below 0"));
            }
            quote!(::sous_api::ParamType::Integer { min: #min, max: #max })
        }
        Base::Bool => quote!(::sous_api::ParamType::Bool),
        Base::PathBuf => quote!(::sous_api::ParamType::Path),
        Base::Vector(n) => quote!(::sous_api::ParamType::Vector(#n)),
        Base::Text => match kind {
            None => quote!(::sous_api::ParamType::Text),
            Some(Kind::Arm) => quote!(::sous_api::ParamType::Arm),
            Some(Kind::Key) => quote!(::sous_api::ParamType::Key),
            Some(Kind::Event) => quote!(::sous_api::ParamType::Event),
            Some(Kind::Path) => quote!(::sous_api::ParamType::Path),
            Some(Kind::Choice(names)) => {
                quote!(::sous_api::ParamType::Choice(::std::vec![
                    #(::std::string::String::from(#names)),*
                ]))
            }
        },
    })
}

fn bound(
    v: Option<&Value>,
    scalar: fn(&Value) -> syn::Result<TokenStream2>,
) -> syn::Result<TokenStream2> {
    Ok(match v {
        Some(v) => {
            let t = scalar(v)?;
            quote!(::core::option::Option::Some(#t))
        }
        None => quote!(::core::option::Option::None),
    })
}

fn literal_number(v: &Value) -> Option<f64> {
    match v {
        Value::Num { value, .. } => Some(*value),
        _ => None,
    }
}

fn check_order(attrs: &ParamAttrs) -> syn::Result<()> {
    if let (Some(lo), Some(hi)) = (
        attrs.min.as_ref().and_then(literal_number),
        attrs.max.as_ref().and_then(literal_number),
    ) && lo > hi
        && let Some(max) = &attrs.max
    {
        return Err(Error::new(max.span(), "`max` is below `min`"));
    }
    Ok(())
}

/// An `f64` expression.
fn number(v: &Value) -> syn::Result<TokenStream2> {
    match v {
        Value::Num { value, span, .. } => {
            if !value.is_finite() {
                return Err(Error::new(*span, "expected a finite number"));
            }
            let lit = TokenLiteral::f64_unsuffixed(value.abs());
            Ok(if value.is_sign_negative() {
                quote!(-#lit)
            } else {
                quote!(#lit)
            })
        }
        Value::Expr(e) => Ok(quote!({
            let v: f64 = #e;
            v
        })),
        other => Err(Error::new(other.span(), "expected a number")),
    }
}

/// An `i64` expression.
fn integer(v: &Value) -> syn::Result<TokenStream2> {
    match v {
        Value::Num {
            int: Some(i), span, ..
        } => {
            let i = i64::try_from(*i).map_err(|_| Error::new(*span, "out of the range of i64"))?;
            let lit = TokenLiteral::u64_unsuffixed(i.unsigned_abs());
            Ok(if i < 0 { quote!(-#lit) } else { quote!(#lit) })
        }
        Value::Num { span, .. } => Err(Error::new(*span, "expected an integer")),
        Value::Expr(e) => Ok(quote!({
            let v: i64 = #e;
            v
        })),
        other => Err(Error::new(other.span(), "expected an integer")),
    }
}

/// The `sous_api::Literal` expression of a default or an example, checked against the parameter.
fn literal(
    base: Base,
    kind: Option<&Kind>,
    attrs: &ParamAttrs,
    v: &Value,
    what: &str,
) -> syn::Result<TokenStream2> {
    let in_range = |value: f64, span: Span| -> syn::Result<()> {
        let min = attrs.min.as_ref().and_then(literal_number).or(match base {
            Base::Integer { unsigned: true } => Some(0.0),
            _ => None,
        });
        let max = attrs.max.as_ref().and_then(literal_number);
        if min.is_some_and(|m| value < m) || max.is_some_and(|m| value > m) {
            return Err(Error::new(
                span,
                format!("the {what} is out of the parameter's range"),
            ));
        }
        Ok(())
    };
    match base {
        Base::Number => {
            if let Value::Num { value, span, .. } = v {
                in_range(*value, *span)?;
            }
            let t = number(v)?;
            Ok(quote!(::sous_api::Literal::Number(#t)))
        }
        Base::Integer { .. } => {
            if let Value::Num { value, span, .. } = v {
                in_range(*value, *span)?;
            }
            let t = integer(v)?;
            Ok(quote!(::sous_api::Literal::Integer(#t)))
        }
        Base::Bool => match v {
            Value::Bool(b, _) => Ok(quote!(::sous_api::Literal::Bool(#b))),
            Value::Expr(e) => Ok(quote!(::sous_api::Literal::Bool({
                let v: bool = #e;
                v
            }))),
            other => Err(Error::new(other.span(), "expected `true` or `false`")),
        },
        Base::Text | Base::PathBuf => match v {
            Value::Str(s, span) => {
                match kind {
                    Some(Kind::Choice(names)) if !names.contains(s) => {
                        return Err(Error::new(
                            *span,
                            format!("the {what} must be one of {}", names.join(", ")),
                        ));
                    }
                    Some(Kind::Key | Kind::Event) if s.is_empty() => {
                        return Err(Error::new(*span, "a key or event name cannot be empty"));
                    }
                    _ => {}
                }
                Ok(quote!(::sous_api::Literal::Text(::std::string::String::from(#s))))
            }
            Value::Expr(e) => Ok(quote!(::sous_api::Literal::Text(
                ::std::string::String::from({
                    let v: &str = #e;
                    v
                })
            ))),
            other => Err(Error::new(other.span(), "expected a string")),
        },
        Base::Vector(n) => {
            let items = match v {
                Value::Vector(items, span) => {
                    if items.len() != n {
                        return Err(Error::new(
                            *span,
                            format!("expected {n} numbers, found {}", items.len()),
                        ));
                    }
                    let items = items.iter().map(number).collect::<syn::Result<Vec<_>>>()?;
                    quote!(::std::vec![#(#items),*])
                }
                Value::Repeat(item, count, span) => {
                    if *count != n {
                        return Err(Error::new(
                            *span,
                            format!("expected {n} numbers, found {count}"),
                        ));
                    }
                    let item = number(item)?;
                    quote!(::std::vec![#item; #n])
                }
                other => {
                    return Err(Error::new(
                        other.span(),
                        format!("expected {n} numbers in parentheses, `(x, y, z)`"),
                    ));
                }
            };
            Ok(quote!(::sous_api::Literal::Vector(#items)))
        }
    }
}
