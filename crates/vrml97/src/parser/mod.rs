//! The schema-driven recursive-descent parser (ISO/IEC 14772-1 clause 4 and annex A).
//!
//! Field types decide how values are read (§5); node classes decide which nodes may appear
//! in which field (§4.6.5); names are resolved as the standard scopes them: DEF names per
//! file, per PROTO body and per PROTO field default (§4.6.2, §4.8.3), PROTO names per file
//! and per enclosing PROTO body (§4.8.1). A later DEF of the same name rebinds it (§4.6.2).
//! `IS` is checked against the enclosing PROTO's interface by the access table of §4.8.3;
//! ROUTEs are checked for existence, direction and type (§4.10). Nesting is bounded by
//! [`crate::Limits::max_depth`], so no input can overflow the stack.
//!
//! The first error stops parsing; warnings (unknown node types skipped, X3D statements) are
//! collected.
//!
//! This module reads statements, nodes and field values; `scope` resolves names, `proto`
//! reads PROTO, EXTERNPROTO and Script declarations and checks `IS`, `route` reads and
//! checks ROUTEs, and `skip` steps over unknown nodes and fields.

use std::collections::HashMap;
use std::rc::Rc;

use crate::ast::*;
use crate::diagnostics::Diagnostic;
use crate::header::read_header;
use crate::lexer::Tok;
use crate::schema::{self, NodeClass, NodeSchema};
use crate::source::{FileId, Origin, Span};
use crate::values::{Cursor, PResult, SyntaxError};
use crate::LoadOptions;

mod proto;
mod route;
mod scope;
mod skip;

use scope::{DefKind, Iface, NType, ProtoInfo};

/// The parser's state: the token cursor, the warnings so far and the scopes of names.
struct Parser<'a, 'o> {
    c: Cursor<'a>,
    file: FileId,
    opts: &'o LoadOptions,
    warnings: Vec<Diagnostic>,
    depth: usize,
    x3d: bool,
    protos: Vec<HashMap<String, Rc<ProtoInfo>>>,
    defs: Vec<HashMap<String, DefKind>>,
    /// Parallel to `defs`: whether lookups continue into the enclosing namespace (true for
    /// PROTO field defaults, which may USE names of the scope the PROTO is declared in).
    see_outer: Vec<bool>,
    /// Names of the PROTOs whose declarations we are inside (a PROTO may not instance
    /// itself, §4.8.3).
    defining: Vec<String>,
    /// Interface of the PROTO whose body we are in (`None` inside field defaults).
    iface: Vec<Option<Iface>>,
    /// ROUTEs found inside an MFNode list, waiting to be given to the node whose field the
    /// list is.
    list_routes: Vec<Route>,
    /// Whether a node owns the values being read: true in node bodies, false in PROTO
    /// field defaults (whose list ROUTEs are dropped).
    owned_values: Vec<bool>,
}

/// Parses a whole file's text: header, then statements.
pub(crate) fn parse_document(
    text: &str,
    file: FileId,
    opts: &LoadOptions,
) -> Result<(Document, Vec<Diagnostic>), (Diagnostic, Vec<Diagnostic>)> {
    let origin = |span| Some(Origin { file, span });
    let info = match read_header(text) {
        Ok(i) => i,
        Err((code, msg, span)) => return Err((Diagnostic::error(code, msg, origin(span)), vec![])),
    };
    let mut p = Parser {
        c: Cursor::new(text, info.body_start),
        file,
        opts,
        warnings: Vec::new(),
        depth: 0,
        x3d: info.x3d,
        protos: vec![HashMap::new()],
        defs: vec![HashMap::new()],
        see_outer: vec![false],
        defining: Vec::new(),
        iface: vec![None],
        list_routes: Vec::new(),
        owned_values: vec![true],
    };
    if let Some((code, msg, span)) = info.warning {
        p.warnings
            .push(Diagnostic::warning(code, msg, origin(span)));
    }
    match p.statements(true) {
        Ok(statements) => Ok((
            Document {
                header: info.header,
                statements,
            },
            p.warnings,
        )),
        Err(e) => Err((
            Diagnostic::error(e.code, e.message, origin(e.span)),
            p.warnings,
        )),
    }
}

fn err(code: &'static str, message: impl Into<String>, span: Span) -> SyntaxError {
    SyntaxError {
        code,
        message: message.into(),
        span,
    }
}

impl<'a> Parser<'a, '_> {
    fn origin(&self, span: Span) -> Option<Origin> {
        Some(Origin {
            file: self.file,
            span,
        })
    }

    fn warn(&mut self, code: &'static str, msg: String, span: Span) {
        let o = self.origin(span);
        self.warnings.push(Diagnostic::warning(code, msg, o));
    }

    fn ident(&mut self, what: &str) -> PResult<Ident> {
        let (name, span) = self.c.ident(what)?;
        Ok(Ident {
            name: name.to_string(),
            span,
        })
    }

    fn enter(&mut self, span: Span) -> PResult<()> {
        self.depth += 1;
        if self.depth > self.opts.limits.max_depth {
            return Err(err(
                "too-deep",
                format!(
                    "nesting deeper than {} levels (Limits::max_depth)",
                    self.opts.limits.max_depth
                ),
                span,
            ));
        }
        Ok(())
    }

    /// Statements until end of file (top level) or `}` (PROTO body, not consumed).
    fn statements(&mut self, top: bool) -> PResult<Vec<Statement>> {
        let mut out = Vec::new();
        loop {
            match self.c.tok.kind {
                Tok::Eof if top => return Ok(out),
                Tok::RBrace if !top => return Ok(out),
                Tok::Ident => {}
                _ => {
                    return Err(self.c.expected(if top {
                        "a node, PROTO, EXTERNPROTO or ROUTE"
                    } else {
                        "a node, PROTO, EXTERNPROTO, ROUTE or '}'"
                    }))
                }
            }
            match self.c.cur() {
                "PROTO" => out.push(Statement::Proto(self.proto()?)),
                "EXTERNPROTO" => out.push(Statement::ExternProto(self.externproto()?)),
                "ROUTE" => {
                    if let Some(r) = self.route()? {
                        out.push(Statement::Route(r));
                    }
                }
                kw @ ("PROFILE" | "COMPONENT" | "META" | "UNIT" | "IMPORT" | "EXPORT") => {
                    self.x3d_statement(kw)?
                }
                _ => {
                    if let Some(n) = self.node_statement(None, "")? {
                        out.push(Statement::Node(n));
                    }
                }
            }
        }
    }

    /// X3D classic-encoding statements: skipped with a warning in `#X3D` files, errors in
    /// VRML97 files.
    fn x3d_statement(&mut self, kw: &str) -> PResult<()> {
        let start = self.c.tok.span;
        if !self.x3d && kw != "EXPORT" {
            return Err(err(
                "x3d-statement",
                format!("`{kw}` is an X3D statement, not allowed in a VRML97 file"),
                start,
            ));
        }
        self.c.bump();
        let n = match kw {
            "PROFILE" => 1,
            "COMPONENT" => 1,
            "META" => 2,
            "UNIT" => 3,
            _ => 0,
        };
        for _ in 0..n {
            match self.c.tok.kind {
                Tok::Ident | Tok::Str | Tok::Int | Tok::Float => {
                    self.c.bump();
                }
                _ => return Err(self.c.expected(&format!("the arguments of {kw}"))),
            }
        }
        if kw == "IMPORT" || kw == "EXPORT" {
            self.c.ident("a node name")?;
            if kw == "IMPORT" {
                self.c.expect(Tok::Period, "'.'")?;
                self.c.ident("an exported name")?;
            }
            if self.c.at_kw("AS") {
                self.c.bump();
                self.c.ident("a name after AS")?;
            }
        }
        let span = start.to(self.c.tok.span);
        let note = if self.x3d {
            ""
        } else {
            " (EXPORT is X3D, not VRML97; it only names nodes for importers, so it is ignored)"
        };
        self.warn(
            "x3d-statement",
            format!("X3D `{kw}` statement skipped{note}"),
            span,
        );
        Ok(())
    }

    /// `[DEF name] Type { … }` or `USE name`. `None` when an unknown node was skipped.
    fn node_statement(
        &mut self,
        required: Option<NodeClass>,
        context: &str,
    ) -> PResult<Option<NodeStatement>> {
        if self.c.at_kw("USE") {
            self.c.bump();
            let name = self.ident("a DEF name after USE")?;
            let Some(kind) = self.lookup_def(&name.name) else {
                return Err(err(
                    "undefined-use",
                    format!(
                        "USE of `{}`, which is not DEFined before this point in this scope",
                        name.name
                    ),
                    name.span,
                ));
            };
            if let DefKind::Skipped = kind {
                return Ok(None);
            }
            self.check_class(kind.eff(), required, context, name.span)?;
            return Ok(Some(NodeStatement::Use(name)));
        }
        let start = self.c.tok.span;
        let def = if self.c.at_kw("DEF") {
            self.c.bump();
            Some(self.ident("a name after DEF")?)
        } else {
            None
        };
        if self.c.tok.kind != Tok::Ident {
            return Err(self.c.expected("a node type name"));
        }
        let type_name = self.ident("a node type name")?;
        if matches!(
            type_name.name.as_str(),
            "DEF"
                | "USE"
                | "PROTO"
                | "EXTERNPROTO"
                | "ROUTE"
                | "IS"
                | "TO"
                | "NULL"
                | "TRUE"
                | "FALSE"
        ) {
            return Err(err(
                "syntax",
                format!(
                    "expected a node type name, found keyword `{}`",
                    type_name.name
                ),
                type_name.span,
            ));
        }
        let resolved = self.resolve_type(&type_name.name);
        if resolved.is_none() && self.defining.contains(&type_name.name) {
            return Err(err(
                "recursive-proto",
                format!(
                    "PROTO `{}` is instanced inside its own definition (§4.8.3 forbids recursion)",
                    type_name.name
                ),
                type_name.span,
            ));
        }
        let Some(ntype) = resolved else {
            if self.opts.strict {
                return Err(err(
                    "unknown-node",
                    format!("unknown node type `{}`", type_name.name),
                    type_name.span,
                ));
            }
            if self.c.tok.kind != Tok::LBrace {
                return Err(self
                    .c
                    .expected(&format!("'{{' after node type `{}`", type_name.name)));
            }
            self.skip_unknown_body()?;
            let span = start.to(type_name.span);
            self.warn(
                "unknown-node",
                format!("unknown node type `{}` skipped", type_name.name),
                span,
            );
            if let (Some(d), Some(scope)) = (&def, self.defs.last_mut()) {
                scope.insert(d.name.clone(), DefKind::Skipped);
            }
            return Ok(None);
        };
        let kind = match &ntype {
            NType::Builtin(s) if s.name == "Script" => DefKind::Script(Rc::new(Vec::new())),
            NType::Builtin(s) => DefKind::Builtin(s),
            NType::Proto(p) => DefKind::Proto(p.clone()),
        };
        self.check_class(kind.eff(), required, context, type_name.span)?;
        if let (Some(d), Some(scope)) = (&def, self.defs.last_mut()) {
            scope.insert(d.name.clone(), kind);
        }
        self.enter(type_name.span)?;
        self.c.expect(Tok::LBrace, "'{'")?;
        let mut node = Node {
            def,
            type_name,
            fields: Vec::new(),
            script_interface: Vec::new(),
            routes: Vec::new(),
            protos: Vec::new(),
            span: start,
        };
        self.node_body(&ntype, &mut node)?;
        let close = self.c.expect(Tok::RBrace, "a field name or '}'")?;
        self.depth -= 1;
        node.span = start.to(close.span);
        if !node.script_interface.is_empty() {
            if let (Some(d), Some(scope)) = (&node.def, self.defs.last_mut()) {
                let iface = node
                    .script_interface
                    .iter()
                    .map(|d| (d.access, d.field_type, d.name.name.clone()))
                    .collect();
                scope.insert(d.name.clone(), DefKind::Script(Rc::new(iface)));
            }
        }
        Ok(Some(NodeStatement::Node(Box::new(node))))
    }

    fn node_body(&mut self, ntype: &NType, node: &mut Node) -> PResult<()> {
        let is_script = matches!(ntype, NType::Builtin(s) if s.name == "Script");
        let type_label = node.type_name.name.clone();
        let first_list_route = self.list_routes.len();
        self.owned_values.push(true);
        loop {
            // ROUTEs read in the list of the previous field belong to this node's body.
            node.routes
                .extend(self.list_routes.drain(first_list_route..));
            if self.c.tok.kind != Tok::Ident {
                self.owned_values.pop();
                return Ok(());
            }
            let word = self.c.cur();
            match word {
                "PROTO" => {
                    let p = self.proto()?;
                    node.protos.push(Statement::Proto(p));
                    continue;
                }
                "EXTERNPROTO" => {
                    let p = self.externproto()?;
                    node.protos.push(Statement::ExternProto(p));
                    continue;
                }
                "ROUTE" => {
                    if let Some(r) = self.route()? {
                        node.routes.push(r);
                    }
                    continue;
                }
                _ => {}
            }
            if is_script {
                if let Some(access) = Access::from_keyword(word) {
                    let d = self.script_decl(access)?;
                    node.script_interface.push(d);
                    continue;
                }
            }
            self.field_assign(ntype, node, is_script, &type_label)?;
        }
    }

    /// One field of a node body: `name value` or `name IS target`. An unknown name is
    /// skipped or rejected by [`Parser::unknown_field`].
    fn field_assign(
        &mut self,
        ntype: &NType,
        node: &mut Node,
        is_script: bool,
        type_label: &str,
    ) -> PResult<()> {
        let name = self.ident("a field name")?;
        let (member, alias) = self.member(ntype, &node.script_interface, &name, type_label);
        let Some((access, ftype)) = member else {
            return self.unknown_field(ntype, &name, type_label);
        };
        if self.c.at_kw("IS") {
            self.c.bump();
            let target = self.ident("an interface name after IS")?;
            self.check_is(access, ftype, &target)?;
            let span = name.span.to(target.span);
            node.fields.push(FieldAssign {
                name,
                value: FieldRhs::Is(target),
                span,
            });
            return Ok(());
        }
        if !matches!(access, Access::Field | Access::ExposedField) {
            return Err(err(
                "value-for-event",
                format!(
                    "`{}` is an {} of `{type_label}`; only fields and exposedFields take values",
                    name.name,
                    access.keyword()
                ),
                name.span,
            ));
        }
        let class = match ntype {
            NType::Builtin(s) if !is_script => {
                schema::field_class(s.name, alias.unwrap_or(&name.name))
            }
            _ => None,
        };
        // Only node-class errors use the context; don't format it for every field.
        let context = match class {
            Some(_) => format!("field `{}` of {type_label}", name.name),
            None => String::new(),
        };
        let value = self.value(ftype, class, &context)?;
        let span = name.span.to(Span::new(
            self.c.tok.span.start as usize,
            self.c.tok.span.start as usize,
        ));
        node.fields.push(FieldAssign {
            name,
            value: FieldRhs::Value(value),
            span,
        });
        Ok(())
    }

    /// The access and type of member `name` of a node of type `ntype` (a Script's members
    /// include its interface declarations so far), and the VRML97 name when `name` is the
    /// X3D name of a field (`children` for `Switch.choice` and `LOD.level`, with a warning).
    fn member(
        &mut self,
        ntype: &NType,
        script_interface: &[InterfaceDecl],
        name: &Ident,
        type_label: &str,
    ) -> (Option<(Access, FieldType)>, Option<&'static str>) {
        let member = match ntype {
            NType::Builtin(s) => s.member(&name.name).or_else(|| {
                if s.name == "Script" {
                    schema::member_of(
                        script_interface
                            .iter()
                            .map(|d| (d.access, d.field_type, d.name.name.as_str())),
                        &name.name,
                    )
                } else {
                    None
                }
            }),
            NType::Proto(p) => schema::member_of(
                p.iface.iter().map(|(a, t, n)| (*a, *t, n.as_str())),
                &name.name,
            ),
        };
        let (member, alias) = match (member, ntype) {
            (None, NType::Builtin(s)) => match schema::x3d_alias(s.name, &name.name) {
                Some(a) => (s.member(a), Some(a)),
                None => (None, None),
            },
            (m, _) => (m, None),
        };
        if let Some(a) = alias {
            self.warn(
                "x3d-field",
                format!(
                    "`{}` is the X3D name of `{type_label}.{a}`; read as `{a}`",
                    name.name
                ),
                name.span,
            );
        }
        (member, alias)
    }

    /// A field the node type does not have: an X3D or browser extension field (or any
    /// field in an `#X3D` file) is skipped with a warning; anything else is an error, with
    /// the closest field name as a hint.
    fn unknown_field(&mut self, ntype: &NType, name: &Ident, type_label: &str) -> PResult<()> {
        let extension =
            matches!(ntype, NType::Builtin(s) if schema::is_extension_field(s.name, &name.name));
        if extension {
            self.skip_unknown_value()?;
            self.warn(
                "extension-field",
                format!(
                    "`{}` is not a VRML97 field of `{type_label}` (an X3D or browser extension); skipped",
                    name.name
                ),
                name.span,
            );
            return Ok(());
        }
        if self.x3d {
            self.skip_unknown_value()?;
            self.warn(
                "unknown-field",
                format!(
                    "`{type_label}` has no VRML97 field `{}`; skipped",
                    name.name
                ),
                name.span,
            );
            return Ok(());
        }
        let names: Vec<&str> = match ntype {
            NType::Builtin(s) => s.fields.iter().map(|f| f.name).collect(),
            NType::Proto(p) => p.iface.iter().map(|(_, _, n)| n.as_str()).collect(),
        };
        let hint = closest(&name.name, &names)
            .map(|c| format!(" (did you mean `{c}`?)"))
            .unwrap_or_default();
        Err(err(
            "unknown-field",
            format!(
                "`{type_label}` has no field or event named `{}`{hint}",
                name.name
            ),
            name.span,
        ))
    }

    /// A value of type `ty`; node values must fit `class`.
    fn value(
        &mut self,
        ty: FieldType,
        class: Option<NodeClass>,
        context: &str,
    ) -> PResult<FieldValue<NodeStatement>> {
        match ty {
            FieldType::SFNode => {
                if self.c.at_kw("NULL") {
                    self.c.bump();
                    return Ok(FieldValue::SFNode(None));
                }
                if self.c.tok.kind != Tok::Ident {
                    return Err(self.c.expected("a node or NULL"));
                }
                Ok(FieldValue::SFNode(self.node_statement(class, context)?))
            }
            FieldType::MFNode => {
                let mut v = Vec::new();
                if self.c.tok.kind == Tok::LBracket {
                    self.c.bump();
                    while self.c.tok.kind != Tok::RBracket {
                        if self.c.tok.kind != Tok::Ident {
                            return Err(self.c.expected("a node or ']'"));
                        }
                        if self.c.at_kw("ROUTE") {
                            self.list_route()?;
                            continue;
                        }
                        if let Some(n) = self.node_statement(class, context)? {
                            v.push(n);
                        }
                    }
                    self.c.bump();
                } else if self.c.at_kw("NULL") {
                    self.c.bump();
                } else {
                    if self.c.tok.kind != Tok::Ident {
                        return Err(self.c.expected("a node or '['"));
                    }
                    if let Some(n) = self.node_statement(class, context)? {
                        v.push(n);
                    }
                }
                Ok(FieldValue::MFNode(v))
            }
            t => self.c.plain_value(t, self.opts.limits.max_values),
        }
    }
}

/// The candidate within a small edit distance of `name`, for "did you mean" hints.
fn closest<'c>(name: &str, candidates: &[&'c str]) -> Option<&'c str> {
    if name.len() > 64 {
        return None;
    }
    fn distance(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut cur = vec![i + 1; b.len() + 1];
            for (j, cb) in b.iter().enumerate() {
                let sub = prev[j] + usize::from(ca != *cb);
                cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
            }
            prev = cur;
        }
        prev[b.len()]
    }
    candidates
        .iter()
        .map(|c| (distance(name, c), *c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 4) && *d < c.len())
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// `urn:web3d:vrml97:node:Type` (and the X3D spelling) names a built-in node type.
pub(crate) fn builtin_urn(url: &str) -> Option<&'static NodeSchema> {
    let rest = url
        .strip_prefix("urn:web3d:vrml97:node:")
        .or_else(|| url.strip_prefix("urn:web3d:x3d:node:"))?;
    schema::node(rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Document, Diagnostic> {
        crate::parse_str("t.wrl", s, &LoadOptions::default())
            .map(|(_, d, _)| d)
            .map_err(|e| e.first().clone())
    }

    fn code(s: &str) -> &'static str {
        parse(&format!("#VRML V2.0 utf8\n{s}")).unwrap_err().code
    }

    #[test]
    fn parses_nodes() {
        let d = parse("#VRML V2.0 utf8\nDEF T Transform { translation 1 2 3 children [ Shape { geometry Box {} } USE T ] }").unwrap();
        assert_eq!(d.statements.len(), 1);
        let Statement::Node(NodeStatement::Node(n)) = &d.statements[0] else {
            panic!()
        };
        assert_eq!(n.type_name.name, "Transform");
        assert_eq!(n.fields.len(), 2);
    }

    #[test]
    fn errors() {
        assert_eq!(code("Shape { apperance Appearance {} }"), "unknown-field");
        assert_eq!(code("Group { children Coordinate {} }"), "wrong-node-class");
        assert_eq!(code("Shape { geometry USE X }"), "undefined-use");
        assert_eq!(
            code("IndexedFaceSet { set_coordIndex [0 1 2] }"),
            "value-for-event"
        );
        assert_eq!(code("Group { children IS foo }"), "is-outside-proto");
        assert_eq!(
            code("Script { exposedField SFBool v TRUE }"),
            "exposedfield-in-script"
        );
        assert_eq!(
            code("PROTO N [ eventIn SFBool set_foo exposedField MFNode foo [] ] { Group {} }"),
            "interface-conflict"
        );
        assert_eq!(code("Switch { whichChoice 0 0 0 }"), "syntax");
        assert_eq!(
            code("DEF A TimeSensor {} DEF B Transform {} ROUTE A.time TO B.set_translation"),
            "route-type"
        );
        assert_eq!(
            code("DEF A TimeSensor {} ROUTE A.cycleInterval_changed TO A.isActive"),
            "route-direction"
        );
        assert_eq!(code("IMPORT A.b AS c"), "x3d-statement");
        assert_eq!(code("Group { children [ Group {"), "syntax");
        assert_eq!(code(&"Group { children [".repeat(300)), "too-deep");
    }

    #[test]
    fn recursive_proto() {
        assert_eq!(
            code("PROTO P [] { Group { children P {} } }"),
            "recursive-proto"
        );
    }

    #[test]
    fn hints() {
        let e = parse("#VRML V2.0 utf8\nShape { apperance Appearance {} }").unwrap_err();
        assert!(
            e.message.ends_with("(did you mean `appearance`?)"),
            "{}",
            e.message
        );
        assert_eq!(closest("zzzz", &["appearance"]), None);
    }

    #[test]
    fn scopes() {
        assert_eq!(
            code("DEF M Shape {} PROTO P [] { Group { children USE M } }"),
            "undefined-use"
        );
        assert!(parse("#VRML V2.0 utf8\nDEF A Group {} DEF A Group {} USE A").is_ok());
        assert!(parse("#VRML V2.0 utf8\nPROTO P [ field SFFloat r 1 ] { Sphere { radius IS r } } Shape { geometry P { r 2 } }").is_ok());
        assert_eq!(
            code(
                "PROTO P [ field SFFloat r 1 ] { Sphere { radius IS r } } Group { children P {} }"
            ),
            "wrong-node-class"
        );
        assert_eq!(
            code("PROTO P [ field SFInt32 r 1 ] { Sphere { radius IS r } }"),
            "is-type-mismatch"
        );
        assert_eq!(
            code("PROTO P [ eventIn SFFloat r ] { Sphere { radius IS r } }"),
            "is-access-mismatch"
        );
    }

    #[test]
    fn unknown_nodes_are_skipped() {
        let (d, w) = parse_document(
            "#VRML V2.0 utf8\nGroup { children [ Foo { a [ 1 2 { } ] } Shape {} ] } DEF X Bar {} ROUTE X.a TO X.b",
            FileId(0),
            &LoadOptions::default(),
        )
        .unwrap();
        let codes: Vec<_> = w.iter().map(|d| d.code).collect();
        assert_eq!(codes, ["unknown-node", "unknown-node", "route-skipped"]);
        assert_eq!(d.statements.len(), 1);
        // A DEF inside a skipped node: its USE is skipped too.
        let (d, _) = parse_document(
            "#VRML V2.0 utf8\nFoo { light DEF L DirectionalLight {} } Group { children USE L }",
            FileId(0),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(d.statements.len(), 1);
        let strict = LoadOptions {
            strict: true,
            ..Default::default()
        };
        assert!(parse_document("#VRML V2.0 utf8\nFoo {}", FileId(0), &strict).is_err());
    }
}
