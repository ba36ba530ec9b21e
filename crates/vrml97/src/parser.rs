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

type Iface = Rc<Vec<(Access, FieldType, String)>>;

/// What the parser knows about a PROTO or EXTERNPROTO in scope.
#[derive(Debug)]
struct ProtoInfo {
    iface: Iface,
    /// The built-in type of the first body node (what an instance is), when known.
    eff: Option<&'static NodeSchema>,
}

/// What a DEF name refers to, for USE class checks and ROUTE typing.
#[derive(Clone, Debug)]
enum DefKind {
    Builtin(&'static NodeSchema),
    Script(Iface),
    Proto(Rc<ProtoInfo>),
    /// An unknown node type that was skipped.
    Skipped,
}

impl DefKind {
    fn eff(&self) -> Option<&'static NodeSchema> {
        match self {
            DefKind::Builtin(s) => Some(s),
            DefKind::Script(_) => schema::node("Script"),
            DefKind::Proto(p) => p.eff,
            DefKind::Skipped => None,
        }
    }

    /// `Ok(None)`: no such member; `Err(())`: unknown (skipped node), no check possible.
    fn member(&self, name: &str) -> Result<Option<(Access, FieldType)>, ()> {
        match self {
            DefKind::Builtin(s) => Ok(s.member(name)),
            DefKind::Script(iface) => {
                let builtin = schema::node("Script").and_then(|s| s.member(name));
                Ok(builtin.or_else(|| {
                    schema::member_of(iface.iter().map(|(a, t, n)| (*a, *t, n.as_str())), name)
                }))
            }
            DefKind::Proto(p) => Ok(schema::member_of(
                p.iface.iter().map(|(a, t, n)| (*a, *t, n.as_str())),
                name,
            )),
            DefKind::Skipped => Err(()),
        }
    }
}

enum NType {
    Builtin(&'static NodeSchema),
    Proto(Rc<ProtoInfo>),
}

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

    /// The DEF named `name` visible here (§4.6.2: the latest DEF before this point).
    fn lookup_def(&self, name: &str) -> Option<DefKind> {
        for (i, d) in self.defs.iter().enumerate().rev() {
            if let Some(k) = d.get(name) {
                return Some(k.clone());
            }
            if !self.see_outer.get(i).copied().unwrap_or(false) {
                break;
            }
        }
        None
    }

    fn resolve_type(&self, name: &str) -> Option<NType> {
        for scope in self.protos.iter().rev() {
            if let Some(p) = scope.get(name) {
                return Some(NType::Proto(p.clone()));
            }
        }
        schema::node(name).map(NType::Builtin)
    }

    fn check_class(
        &self,
        eff: Option<&'static NodeSchema>,
        required: Option<NodeClass>,
        context: &str,
        span: Span,
    ) -> PResult<()> {
        if let (Some(eff), Some(class)) = (eff, required) {
            if !eff.fits(class) {
                return Err(err(
                    "wrong-node-class",
                    format!(
                        "expected {} in {context}, found a {} node",
                        class.describe(),
                        eff.name
                    ),
                    span,
                ));
            }
        }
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
            let name = self.ident("a field name")?;
            let member = match ntype {
                NType::Builtin(s) => s.member(&name.name).or_else(|| {
                    if is_script {
                        schema::member_of(
                            node.script_interface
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
            // X3D's `children` for Switch.choice and LOD.level.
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
            let Some((access, ftype)) = member else {
                let extension = matches!(ntype, NType::Builtin(s) if schema::is_extension_field(s.name, &name.name));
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
                    continue;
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
                    continue;
                }
                let names: Vec<&str> = match ntype {
                    NType::Builtin(s) => s.fields.iter().map(|f| f.name).collect(),
                    NType::Proto(p) => p.iface.iter().map(|(_, _, n)| n.as_str()).collect(),
                };
                let hint = closest(&name.name, &names)
                    .map(|c| format!(" (did you mean `{c}`?)"))
                    .unwrap_or_default();
                return Err(err(
                    "unknown-field",
                    format!(
                        "`{type_label}` has no field or event named `{}`{hint}",
                        name.name
                    ),
                    name.span,
                ));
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
                continue;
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
        }
    }

    /// Skips the `{ … }` body of an unknown node (or a `[ … ]` list of an unknown field).
    /// DEF names inside it are recorded as skipped, so that a later USE of one is skipped
    /// too rather than reported undefined.
    fn skip_unknown_body(&mut self) -> PResult<()> {
        let closing = if self.c.tok.kind == Tok::LBracket {
            "a closing bracket"
        } else {
            "'}' closing the unknown node"
        };
        let mut depth = 0usize;
        loop {
            match self.c.tok.kind {
                Tok::LBrace | Tok::LBracket => depth += 1,
                Tok::RBrace | Tok::RBracket => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        self.c.bump();
                        return Ok(());
                    }
                }
                Tok::Ident if self.c.cur() == "DEF" => {
                    self.c.bump();
                    if self.c.tok.kind == Tok::Ident {
                        let name = self.c.cur().to_string();
                        if let Some(scope) = self.defs.last_mut() {
                            scope.insert(name, DefKind::Skipped);
                        }
                    }
                    continue;
                }
                Tok::Eof => return Err(self.c.expected(closing)),
                Tok::Error => return Err(self.c.expected("a token")),
                _ if depth == 0 => return Err(self.c.expected("'{'")),
                _ => {}
            }
            self.c.bump();
        }
    }

    /// A value for an unknown field in an X3D file (or an extension field), skipped without
    /// knowing its type. DEF names in it are recorded as skipped, lists included.
    fn skip_unknown_value(&mut self) -> PResult<()> {
        match self.c.tok.kind {
            Tok::LBracket => self.skip_unknown_body(),
            Tok::Str => {
                self.c.bump();
                Ok(())
            }
            Tok::Int | Tok::Float => {
                while matches!(self.c.tok.kind, Tok::Int | Tok::Float) {
                    self.c.bump();
                }
                Ok(())
            }
            Tok::Ident => {
                match self.c.cur() {
                    "TRUE" | "FALSE" | "NULL" => {
                        self.c.bump();
                    }
                    "USE" => {
                        self.c.bump();
                        self.c.ident("a name")?;
                    }
                    "DEF" => {
                        self.c.bump();
                        let (name, _) = self.c.ident("a name")?;
                        if let Some(scope) = self.defs.last_mut() {
                            scope.insert(name.to_string(), DefKind::Skipped);
                        }
                        self.c.ident("a node type")?;
                        self.skip_unknown_body()?;
                    }
                    _ => {
                        self.c.bump();
                        self.skip_unknown_body()?;
                    }
                }
                Ok(())
            }
            _ => Err(self.c.expected("a field value")),
        }
    }

    /// §4.8.3: a node member may be bound with IS to an interface member of the enclosing
    /// PROTO when the types are equal and the access types are compatible.
    fn check_is(&mut self, node_access: Access, ftype: FieldType, target: &Ident) -> PResult<()> {
        let Some(Some(iface)) = self.iface.last() else {
            return Err(err(
                "is-outside-proto",
                "IS is only allowed inside a PROTO body",
                target.span,
            ));
        };
        let Some((pa, pt, _)) = iface.iter().find(|(_, _, n)| *n == target.name) else {
            return Err(err(
                "unknown-is",
                format!(
                    "the enclosing PROTO declares no field or event named `{}`",
                    target.name
                ),
                target.span,
            ));
        };
        if *pt != ftype {
            return Err(err(
                "is-type-mismatch",
                format!(
                    "IS `{}`: expected an interface member of type {}, found {}",
                    target.name,
                    ftype.name(),
                    pt.name()
                ),
                target.span,
            ));
        }
        let ok = match node_access {
            Access::ExposedField => true,
            a => a == *pa,
        };
        if !ok && node_access == Access::Field && *pa == Access::ExposedField {
            // §4.8.3 forbids this, but it is common and harmless in a static world: the field
            // takes the value; only later events to the exposedField would be lost.
            let msg = format!(
                "IS `{}`: a node field bound to an interface exposedField (§4.8.3 allows only a field); events to it will not reach the node",
                target.name
            );
            self.warn("is-access-lenient", msg, target.span);
            return Ok(());
        }
        if !ok {
            return Err(err(
                "is-access-mismatch",
                format!(
                    "IS `{}`: a node {} cannot be bound to an interface {}",
                    target.name,
                    node_access.keyword(),
                    pa.keyword()
                ),
                target.span,
            ));
        }
        Ok(())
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

    fn access_and_type(&mut self) -> PResult<(Access, FieldType, Span)> {
        let start = self.c.tok.span;
        let Some(access) =
            Access::from_keyword(self.c.cur()).filter(|_| self.c.tok.kind == Tok::Ident)
        else {
            return Err(self.c.expected("field, exposedField, eventIn or eventOut"));
        };
        self.c.bump();
        let Some(ty) = FieldType::from_name(self.c.cur()).filter(|_| self.c.tok.kind == Tok::Ident)
        else {
            return Err(self.c.expected("a field type (SFBool … MFVec3f)"));
        };
        self.c.bump();
        Ok((access, ty, start))
    }

    /// A default value in a PROTO interface: own DEF namespace, no IS (§4.8.3).
    fn default_value(&mut self, ty: FieldType, name: &str) -> PResult<FieldValue<NodeStatement>> {
        self.defs.push(HashMap::new());
        self.see_outer.push(true);
        self.iface.push(None);
        self.owned_values.push(false);
        let v = self.value(ty, None, &format!("the default of `{name}`"));
        self.owned_values.pop();
        self.iface.pop();
        self.see_outer.pop();
        self.defs.pop();
        v
    }

    fn interface(&mut self, with_values: bool) -> PResult<Vec<InterfaceDecl>> {
        let is_extern = !with_values;
        self.c.expect(Tok::LBracket, "'[' to open the interface")?;
        let mut out: Vec<InterfaceDecl> = Vec::new();
        while self.c.tok.kind != Tok::RBracket {
            let (access, field_type, start) = self.access_and_type()?;
            let name = self.ident("a field or event name")?;
            let value = if with_values && matches!(access, Access::Field | Access::ExposedField) {
                Some(FieldRhs::Value(self.default_value(field_type, &name.name)?))
            } else {
                let k = self.c.tok.kind;
                let next_is_decl = (k == Tok::Ident
                    && Access::from_keyword(self.c.cur()).is_some())
                    || k == Tok::RBracket;
                if !next_is_decl {
                    let what = if with_values {
                        format!(
                            "`{}` is an {}: it takes no value",
                            name.name,
                            access.keyword()
                        )
                    } else {
                        format!(
                            "EXTERNPROTO declarations take no values (after `{}`)",
                            name.name
                        )
                    };
                    return Err(err("value-for-event", what, self.c.tok.span));
                }
                None
            };
            if let Err(e) = self.check_decl_conflict(&out, access, &name) {
                if !is_extern {
                    return Err(e);
                }
                // EXTERNPROTOs written for several browsers sometimes list one name with two
                // types; the first declaration is used.
                self.warn(
                    e.code,
                    format!("{}; the first declaration is used", e.message),
                    e.span,
                );
            }
            let span = start.to(name.span);
            out.push(InterfaceDecl {
                access,
                field_type,
                name,
                value,
                span,
            });
        }
        self.c.bump();
        Ok(out)
    }

    /// Names in one interface must be distinct, counting the implicit `set_x`/`x_changed`
    /// of exposedFields (§4.7, §4.8.2).
    fn check_decl_conflict(
        &self,
        prev: &[InterfaceDecl],
        access: Access,
        name: &Ident,
    ) -> PResult<()> {
        let aliases = |a: Access, n: &str| -> Vec<String> {
            if a == Access::ExposedField {
                vec![n.to_string(), format!("set_{n}"), format!("{n}_changed")]
            } else {
                vec![n.to_string()]
            }
        };
        let mine = aliases(access, &name.name);
        for d in prev {
            let theirs = aliases(d.access, &d.name.name);
            if let Some(clash) = mine.iter().find(|m| theirs.contains(m)) {
                return Err(SyntaxError {
                    code: "interface-conflict",
                    message: format!(
                        "`{}` conflicts with the earlier {} `{}` (both define `{clash}`)",
                        name.name,
                        d.access.keyword(),
                        d.name.name
                    ),
                    span: name.span,
                });
            }
        }
        Ok(())
    }

    fn proto(&mut self) -> PResult<ProtoDecl> {
        let start = self.c.bump().span;
        let name = self.ident("a PROTO name")?;
        self.enter(name.span)?;
        self.defining.push(name.name.clone());
        let interface = self.interface(true);
        let interface = match interface {
            Ok(i) => i,
            Err(e) => {
                self.defining.pop();
                return Err(e);
            }
        };
        let iface: Iface = Rc::new(
            interface
                .iter()
                .map(|d| (d.access, d.field_type, d.name.name.clone()))
                .collect(),
        );
        self.c.expect(Tok::LBrace, "'{' to open the PROTO body")?;
        self.protos.push(HashMap::new());
        self.defs.push(HashMap::new());
        self.see_outer.push(false);
        self.iface.push(Some(iface.clone()));
        let body = self.statements(false);
        self.defining.pop();
        let eff = body.as_ref().ok().and_then(|body| {
            body.iter().find_map(|s| match s {
                Statement::Node(NodeStatement::Node(n)) => {
                    Some(self.eff_of_type(&n.type_name.name))
                }
                Statement::Node(NodeStatement::Use(u)) => {
                    Some(self.lookup_def(&u.name).and_then(|k| k.eff()))
                }
                _ => None,
            })
        });
        let eff = eff.flatten();
        self.iface.pop();
        self.see_outer.pop();
        self.defs.pop();
        self.protos.pop();
        let body = body?;
        let close = self.c.expect(Tok::RBrace, "'}' to close the PROTO body")?;
        self.depth -= 1;
        let info = Rc::new(ProtoInfo { iface, eff });
        if let Some(scope) = self.protos.last_mut() {
            scope.insert(name.name.clone(), info);
        }
        Ok(ProtoDecl {
            name,
            interface,
            body,
            span: start.to(close.span),
        })
    }

    fn eff_of_type(&self, name: &str) -> Option<&'static NodeSchema> {
        match self.resolve_type(name) {
            Some(NType::Builtin(s)) => Some(s),
            Some(NType::Proto(p)) => p.eff,
            None => None,
        }
    }

    fn externproto(&mut self) -> PResult<ExternProtoDecl> {
        let start = self.c.bump().span;
        let name = self.ident("an EXTERNPROTO name")?;
        let interface = self.interface(false)?;
        let url_start = self.c.tok.span;
        let urls = match self
            .c
            .plain_value::<NodeStatement>(FieldType::MFString, self.opts.limits.max_values)
        {
            Ok(FieldValue::MFString(v)) => v,
            Ok(_) => Vec::new(),
            Err(_) => return Err(self.c.expected("the EXTERNPROTO URL list (strings)")),
        };
        let end = Span::new(url_start.start as usize, self.c.tok.span.start as usize);
        let iface: Iface = Rc::new(
            interface
                .iter()
                .map(|d| (d.access, d.field_type, d.name.name.clone()))
                .collect(),
        );
        let eff = urls.iter().find_map(|u| builtin_urn(u));
        if let Some(scope) = self.protos.last_mut() {
            scope.insert(name.name.clone(), Rc::new(ProtoInfo { iface, eff }));
        }
        Ok(ExternProtoDecl {
            name,
            interface,
            urls,
            span: start.to(end),
        })
    }

    /// A ROUTE written inside an MFNode list, where VRML97 allows only nodes but many
    /// exporters write ROUTEs among the children. Checked like any ROUTE and, with a
    /// warning, kept as a ROUTE of the body of the node whose field the list is: a ROUTE is
    /// a statement of its scope wherever it is written, so that is what it means. A PROTO
    /// field default has no such node; a ROUTE there is dropped with the warning.
    fn list_route(&mut self) -> PResult<()> {
        let Some(r) = self.route()? else {
            return Ok(());
        };
        if self.owned_values.last() == Some(&true) {
            let msg = "ROUTE inside a node list (VRML97 allows only nodes there); read as a ROUTE of the node that has the list";
            self.warn("route-in-list", msg.into(), r.span);
            self.list_routes.push(r);
        } else {
            let msg = "ROUTE inside the node list of a PROTO field default (VRML97 allows only nodes there); dropped";
            self.warn("route-in-list", msg.into(), r.span);
        }
        Ok(())
    }

    /// A ROUTE; `None` (with a warning) when it connects a skipped unknown node.
    fn route(&mut self) -> PResult<Option<Route>> {
        let start = self.c.bump().span;
        let from_node = self.ident("a node name after ROUTE")?;
        self.c
            .expect(Tok::Period, "'.' between node and event names")?;
        let from_event = self.ident("an eventOut name")?;
        if !self.c.at_kw("TO") {
            return Err(self.c.expected("TO"));
        }
        self.c.bump();
        let to_node = self.ident("a node name after TO")?;
        self.c
            .expect(Tok::Period, "'.' between node and event names")?;
        let to_event = self.ident("an eventIn name")?;
        let route = Route {
            span: start.to(to_event.span),
            from_node,
            from_event,
            to_node,
            to_event,
        };
        let from = self.lookup_def(&route.from_node.name);
        let to = self.lookup_def(&route.to_node.name);
        if matches!(from, Some(DefKind::Skipped)) || matches!(to, Some(DefKind::Skipped)) {
            self.warn(
                "route-skipped",
                "ROUTE to or from a skipped unknown node dropped".into(),
                route.span,
            );
            return Ok(None);
        }
        self.check_route(&route)?;
        Ok(Some(route))
    }

    /// §4.10: both nodes DEFined, from an eventOut (or exposedField) to an eventIn (or
    /// exposedField), same type.
    fn check_route(&self, r: &Route) -> PResult<()> {
        let lookup = |id: &Ident| {
            self.lookup_def(&id.name).ok_or_else(|| {
                err(
                    "undefined-node",
                    format!(
                        "ROUTE names `{}`, which is not DEFined in this scope",
                        id.name
                    ),
                    id.span,
                )
            })
        };
        let from = lookup(&r.from_node)?;
        let to = lookup(&r.to_node)?;
        // Besides the exact name (and the set_/_changed names of exposedFields), a ROUTE may
        // name an eventOut `x_changed` as `x` and an eventIn `set_x` as `x`, as browsers
        // accept; the direction and type rules still apply.
        let resolve =
            |k: &DefKind, name: &str, out: bool| -> Result<Option<(Access, FieldType)>, ()> {
                let m = k.member(name)?;
                let good = |m: Option<(Access, FieldType)>| {
                    m.filter(|(a, _)| {
                        if out {
                            schema::is_event_out(*a)
                        } else {
                            schema::is_event_in(*a)
                        }
                    })
                };
                if good(m).is_some() {
                    return Ok(m);
                }
                let alias = if out {
                    format!("{name}_changed")
                } else {
                    format!("set_{name}")
                };
                Ok(good(k.member(&alias)?).or(m))
            };
        let (Ok(f), Ok(t)) = (
            resolve(&from, &r.from_event.name, true),
            resolve(&to, &r.to_event.name, false),
        ) else {
            return Ok(()); // a skipped unknown node: nothing to check against
        };
        let Some((fa, ft)) = f else {
            return Err(err(
                "unknown-event",
                format!(
                    "`{}` has no eventOut `{}`",
                    r.from_node.name, r.from_event.name
                ),
                r.from_event.span,
            ));
        };
        if !schema::is_event_out(fa) {
            return Err(err(
                "route-direction",
                format!(
                    "expected an eventOut or exposedField to route from, found {} `{}`",
                    fa.keyword(),
                    r.from_event.name
                ),
                r.from_event.span,
            ));
        }
        let Some((ta, tt)) = t else {
            return Err(err(
                "unknown-event",
                format!("`{}` has no eventIn `{}`", r.to_node.name, r.to_event.name),
                r.to_event.span,
            ));
        };
        if !schema::is_event_in(ta) {
            return Err(err(
                "route-direction",
                format!(
                    "expected an eventIn or exposedField to route to, found {} `{}`",
                    ta.keyword(),
                    r.to_event.name
                ),
                r.to_event.span,
            ));
        }
        if ft != tt {
            return Err(err(
                "route-type",
                format!(
                    "ROUTE from {} `{}` to {} `{}`: the types must be equal",
                    ft.name(),
                    r.from_event.name,
                    tt.name(),
                    r.to_event.name
                ),
                r.span,
            ));
        }
        Ok(())
    }

    /// A Script interface declaration (§6.40): `eventIn T n`, `eventOut T n`, `field T n v`,
    /// each optionally `IS x` inside a PROTO body. exposedField is not allowed in VRML97.
    fn script_decl(&mut self, access: Access) -> PResult<InterfaceDecl> {
        let (access, field_type, start) = {
            if access == Access::ExposedField {
                return Err(err(
                    "exposedfield-in-script",
                    "exposedField is not allowed in a VRML97 Script interface (use field, eventIn or eventOut)",
                    self.c.tok.span,
                ));
            }
            self.access_and_type()?
        };
        let name = self.ident("a field or event name")?;
        let value = if self.c.at_kw("IS") {
            self.c.bump();
            let target = self.ident("an interface name after IS")?;
            self.check_is(access, field_type, &target)?;
            Some(FieldRhs::Is(target))
        } else if access == Access::Field {
            Some(FieldRhs::Value(self.value(
                field_type,
                None,
                &format!("Script field `{}`", name.name),
            )?))
        } else {
            None
        };
        Ok(InterfaceDecl {
            access,
            field_type,
            span: start.to(name.span),
            name,
            value,
        })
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
