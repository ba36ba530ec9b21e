//! Expansion of a parsed world into built-in nodes (ISO/IEC 14772-1 §4.8.3, §4.9, §4.6.2):
//! PROTO instances become a copy of the body's first node with `IS` replaced by the
//! instance's field values (or the PROTO's defaults), EXTERNPROTO instances are expanded
//! from the PROTO their URL resolved to, `USE` becomes a clone of the DEF'd node's `Arc`, and
//! every field of every built-in node is present with its default. Nested PROTO instances
//! are bounded by [`crate::Limits::max_depth`] and the node count by
//! [`crate::Limits::max_nodes`], so neither recursion nor exponential copying can run away.

use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use crate::ast::*;
use crate::diagnostics::Diagnostic;
use crate::graph::{NodeRef, XField, XNode, XValue};
use crate::schema::{self, NodeSchema};
use crate::source::{FileId, Origin};
use crate::Limits;

/// What an EXTERNPROTO declaration resolved to.
#[derive(Clone, Debug)]
pub(crate) enum ExternTarget {
    /// The PROTO named `name` at the top level of file `file`.
    Proto { file: FileId, name: String },
    /// A built-in node type named by a `urn:web3d:vrml97:node:` URN.
    Builtin(&'static NodeSchema),
    /// Nothing: instances are skipped.
    Unresolved,
}

/// Key of an EXTERNPROTO declaration: its file and the start of its span.
pub(crate) type ExternKey = (FileId, u32);

#[derive(Clone)]
enum PRef<'d> {
    Local {
        decl: &'d ProtoDecl,
        file: FileId,
        env: Rc<Env<'d>>,
        /// DEFs of the declaring scope, visible (read-only) to field defaults.
        outer: Rc<Defs<'d>>,
    },
    Extern {
        decl: &'d ExternProtoDecl,
        file: FileId,
    },
}

type Env<'d> = HashMap<&'d str, PRef<'d>>;
type Defs<'d> = HashMap<&'d str, Option<NodeRef>>;
type IsEnv = HashMap<String, (XValue, Option<Origin>)>;

struct Frame<'d, 'e> {
    file: FileId,
    env: Env<'d>,
    /// `None` while the DEF'd node is still being built (a USE inside its own body).
    defs: Defs<'d>,
    /// Read-only fallback for USE (PROTO field defaults see their declaring scope).
    outer: Option<Rc<Defs<'d>>>,
    is_env: Option<&'e IsEnv>,
    scope: Option<Arc<str>>,
}

pub(crate) struct Expander<'d> {
    docs: &'d [Option<Document>],
    externs: &'d HashMap<ExternKey, ExternTarget>,
    limits: &'d Limits,
    pub warnings: Vec<Diagnostic>,
    count: usize,
    values: usize,
    depth: usize,
    extern_cache: HashMap<(FileId, String), Option<PRef<'d>>>,
}

type XResult<T> = Result<T, Diagnostic>;

impl<'d> Expander<'d> {
    pub(crate) fn new(
        docs: &'d [Option<Document>],
        externs: &'d HashMap<ExternKey, ExternTarget>,
        limits: &'d Limits,
    ) -> Expander<'d> {
        Expander {
            docs,
            externs,
            limits,
            warnings: Vec::new(),
            count: 0,
            values: 0,
            depth: 0,
            extern_cache: HashMap::new(),
        }
    }

    /// Expands the top-level statements of file `file`.
    pub(crate) fn expand_file(&mut self, file: FileId) -> XResult<Vec<NodeRef>> {
        let Some(Some(doc)) = self.docs.get(file.0 as usize) else {
            return Ok(Vec::new());
        };
        let mut frame = Frame {
            file,
            env: HashMap::new(),
            defs: HashMap::new(),
            outer: None,
            is_env: None,
            scope: None,
        };
        let mut out = Vec::new();
        for s in &doc.statements {
            if let Some(n) = self.statement(s, &mut frame, None)? {
                out.push(n);
            }
        }
        Ok(out)
    }

    fn statement(
        &mut self,
        s: &'d Statement,
        frame: &mut Frame<'d, '_>,
        def_override: Option<&str>,
    ) -> XResult<Option<NodeRef>> {
        match s {
            Statement::Proto(p) => {
                let env = Rc::new(frame.env.clone());
                let outer = Rc::new(frame.defs.clone());
                frame.env.insert(
                    &p.name.name,
                    PRef::Local {
                        decl: p,
                        file: frame.file,
                        env,
                        outer,
                    },
                );
                Ok(None)
            }
            Statement::ExternProto(e) => {
                frame.env.insert(
                    &e.name.name,
                    PRef::Extern {
                        decl: e,
                        file: frame.file,
                    },
                );
                Ok(None)
            }
            Statement::Route(_) => Ok(None),
            Statement::Node(ns) => self.node_statement(ns, frame, def_override),
        }
    }

    fn node_statement(
        &mut self,
        ns: &'d NodeStatement,
        frame: &mut Frame<'d, '_>,
        def_override: Option<&str>,
    ) -> XResult<Option<NodeRef>> {
        let n = match ns {
            NodeStatement::Use(id) => {
                let found = frame
                    .defs
                    .get(id.name.as_str())
                    .or_else(|| frame.outer.as_ref().and_then(|o| o.get(id.name.as_str())));
                return Ok(match found {
                    Some(Some(n)) => Some(n.clone()),
                    Some(None) => {
                        self.warnings.push(Diagnostic::warning(
                            "cyclic-use",
                            format!(
                                "USE of `{}` inside its own definition makes a cycle; replaced by NULL",
                                id.name
                            ),
                            Some(Origin {
                                file: frame.file,
                                span: id.span,
                            }),
                        ));
                        None
                    }
                    None => None,
                });
            }
            NodeStatement::Node(n) => n,
        };
        let origin = Origin {
            file: frame.file,
            span: n.span,
        };
        self.enter(origin)?;
        let r = self.node_inner(n, frame, def_override);
        self.depth -= 1;
        r
    }

    /// Nesting of nodes and PROTO instances together is bounded, so that expansion cannot
    /// recurse deeper than parsing was allowed to.
    fn enter(&mut self, origin: Origin) -> XResult<()> {
        self.depth += 1;
        if self.depth > self.limits.max_depth {
            return Err(Diagnostic::error(
                "too-deep",
                format!(
                    "expanded nodes and PROTO instances nested deeper than {} levels (Limits::max_depth; recursive PROTOs?)",
                    self.limits.max_depth
                ),
                Some(origin),
            ));
        }
        Ok(())
    }

    fn node_inner(
        &mut self,
        n: &'d Node,
        frame: &mut Frame<'d, '_>,
        def_override: Option<&str>,
    ) -> XResult<Option<NodeRef>> {
        for p in &n.protos {
            self.statement(p, frame, None)?;
        }
        if let Some(d) = &n.def {
            frame.defs.insert(&d.name, None);
        }
        let def = def_override
            .map(str::to_string)
            .or_else(|| n.def.as_ref().map(|d| d.name.clone()));
        let result = if let Some(p) = frame.env.get(n.type_name.name.as_str()).cloned() {
            self.instantiate(p, n, frame, def)?
        } else if let Some(s) = schema::node(&n.type_name.name) {
            Some(self.builtin(s, n, frame, def)?)
        } else {
            None
        };
        if let Some(d) = &n.def {
            match &result {
                Some(r) => {
                    frame.defs.insert(&d.name, Some(r.clone()));
                }
                None => {
                    frame.defs.remove(d.name.as_str());
                }
            }
        }
        Ok(result)
    }

    fn count(&mut self, origin: Origin) -> XResult<()> {
        self.count += 1;
        if self.count > self.limits.max_nodes {
            return Err(Diagnostic::error(
                "too-many-nodes",
                format!(
                    "expansion makes more than {} nodes (Limits::max_nodes)",
                    self.limits.max_nodes
                ),
                Some(origin),
            ));
        }
        Ok(())
    }

    fn weigh(&mut self, v: &XValue, at: Option<Origin>) -> XResult<()> {
        use FieldValue as V;
        let w = match v {
            V::MFColor(x) | V::MFVec3f(x) => x.len(),
            V::MFFloat(x) => x.len(),
            V::MFInt32(x) => x.len(),
            V::MFRotation(x) => x.len(),
            V::MFString(x) => x.len(),
            V::MFTime(x) => x.len(),
            V::MFVec2f(x) => x.len(),
            V::MFNode(x) => x.len(),
            V::SFImage(i) => i.pixels.len(),
            _ => 1,
        };
        self.values = self.values.saturating_add(w);
        if self.values > self.limits.max_expanded_values {
            return Err(Diagnostic::error(
                "too-many-values",
                format!(
                    "expansion makes more than {} field values (Limits::max_expanded_values)",
                    self.limits.max_expanded_values
                ),
                at,
            ));
        }
        Ok(())
    }

    fn builtin(
        &mut self,
        s: &'static NodeSchema,
        n: &'d Node,
        frame: &mut Frame<'d, '_>,
        def: Option<String>,
    ) -> XResult<NodeRef> {
        let origin = Origin {
            file: frame.file,
            span: n.span,
        };
        self.count(origin)?;
        let mut fields = Vec::with_capacity(s.fields.len());
        for f in &s.fields {
            let Some(default) = &f.default else { continue };
            let x3d = schema::x3d_name_of(s.name, f.name);
            let assign = n
                .fields
                .iter()
                .rev()
                .find(|a| a.name.name == f.name || Some(a.name.name.as_str()) == x3d);
            let (value, origin) = match assign {
                None => (default.clone(), None),
                Some(a) => self.rhs(&a.value, a.span, frame, || default.clone())?,
            };
            self.weigh(&value, origin)?;
            fields.push(XField {
                name: f.name.to_string(),
                value,
                origin,
            });
        }
        if s.name == "Script" {
            for d in &n.script_interface {
                if d.access != Access::Field {
                    continue;
                }
                let (value, origin) = match &d.value {
                    None => (type_default(d.field_type), None),
                    Some(rhs) => self.rhs(rhs, d.span, frame, || type_default(d.field_type))?,
                };
                fields.push(XField {
                    name: d.name.name.clone(),
                    value,
                    origin,
                });
            }
        }
        Ok(Arc::new(XNode {
            type_name: s.name.to_string(),
            def,
            scope: frame.scope.clone(),
            fields,
            origin,
        }))
    }

    fn rhs(
        &mut self,
        rhs: &'d FieldRhs,
        span: crate::source::Span,
        frame: &mut Frame<'d, '_>,
        default: impl FnOnce() -> XValue,
    ) -> XResult<(XValue, Option<Origin>)> {
        Ok(match rhs {
            FieldRhs::Value(v) => (
                self.value(v, frame)?,
                Some(Origin {
                    file: frame.file,
                    span,
                }),
            ),
            FieldRhs::Is(id) => match frame.is_env.and_then(|e| e.get(&id.name)) {
                Some((v, o)) => (v.clone(), *o),
                None => (default(), None),
            },
        })
    }

    fn value(
        &mut self,
        v: &'d FieldValue<NodeStatement>,
        frame: &mut Frame<'d, '_>,
    ) -> XResult<XValue> {
        Ok(match v {
            FieldValue::SFNode(None) => FieldValue::SFNode(None),
            FieldValue::SFNode(Some(ns)) => {
                FieldValue::SFNode(self.node_statement(ns, frame, None)?)
            }
            FieldValue::MFNode(list) => {
                let mut out = Vec::with_capacity(list.len());
                for ns in list {
                    if let Some(n) = self.node_statement(ns, frame, None)? {
                        out.push(n);
                    }
                }
                FieldValue::MFNode(out)
            }
            other => map_plain(other),
        })
    }

    fn instantiate(
        &mut self,
        p: PRef<'d>,
        n: &'d Node,
        frame: &mut Frame<'d, '_>,
        def: Option<String>,
    ) -> XResult<Option<NodeRef>> {
        let origin = Origin {
            file: frame.file,
            span: n.span,
        };
        match p {
            PRef::Extern { decl, file } => {
                match self.externs.get(&(file, decl.span.start)).cloned() {
                    Some(ExternTarget::Builtin(s)) => Ok(Some(self.builtin(s, n, frame, def)?)),
                    Some(ExternTarget::Proto { file: tf, name }) => {
                        match self.target_proto(tf, &name) {
                            Some(target) => self.instantiate(target, n, frame, def),
                            None => Ok(None),
                        }
                    }
                    Some(ExternTarget::Unresolved) | None => Ok(None),
                }
            }
            PRef::Local {
                decl,
                file,
                env,
                outer,
            } => {
                self.enter(origin)?;
                let mut is_env: IsEnv = HashMap::new();
                for d in &decl.interface {
                    if !matches!(d.access, Access::Field | Access::ExposedField) {
                        continue;
                    }
                    let assign = n.fields.iter().rev().find(|a| a.name.name == d.name.name);
                    let entry = match assign {
                        Some(a) => {
                            Some(self.rhs(&a.value, a.span, frame, || type_default(d.field_type))?)
                        }
                        None => match &d.value {
                            Some(FieldRhs::Value(v)) => {
                                let mut df = Frame {
                                    file,
                                    env: (*env).clone(),
                                    defs: HashMap::new(),
                                    outer: Some(outer.clone()),
                                    is_env: None,
                                    scope: frame.scope.clone(),
                                };
                                Some((self.value(v, &mut df)?, Some(Origin { file, span: d.span })))
                            }
                            _ => None,
                        },
                    };
                    if let Some(e) = entry {
                        is_env.insert(d.name.name.clone(), e);
                    }
                }
                let scope = frame.scope.clone().or_else(|| {
                    Some(Arc::from(match &n.def {
                        Some(d) => format!("{}:{}", decl.name.name, d.name),
                        None => decl.name.name.clone(),
                    }))
                });
                let mut body = Frame {
                    file,
                    env: (*env).clone(),
                    defs: HashMap::new(),
                    outer: None,
                    is_env: Some(&is_env),
                    scope,
                };
                let mut result = None;
                for s in &decl.body {
                    if let Some(r) = self.statement(s, &mut body, def.as_deref())? {
                        result = Some(r);
                        break;
                    }
                }
                self.depth -= 1;
                Ok(result)
            }
        }
    }

    /// The PROTO `name` at the top level of file `file`, with the PROTOs declared before it
    /// in scope.
    fn target_proto(&mut self, file: FileId, name: &str) -> Option<PRef<'d>> {
        let key = (file, name.to_string());
        if let Some(c) = self.extern_cache.get(&key) {
            return c.clone();
        }
        let docs = self.docs;
        let mut env: Env<'d> = HashMap::new();
        let mut found = None;
        if let Some(Some(doc)) = docs.get(file.0 as usize) {
            for s in &doc.statements {
                match s {
                    Statement::Proto(p) => {
                        let pr = PRef::Local {
                            decl: p,
                            file,
                            env: Rc::new(env.clone()),
                            outer: Rc::new(HashMap::new()),
                        };
                        if p.name.name == name {
                            found = Some(pr);
                            break;
                        }
                        env.insert(&p.name.name, pr);
                    }
                    Statement::ExternProto(e) => {
                        env.insert(&e.name.name, PRef::Extern { decl: e, file });
                    }
                    _ => {}
                }
            }
        }
        self.extern_cache.insert(key, found.clone());
        found
    }
}

/// Converts a value without nodes from the AST to the expanded representation.
pub(crate) fn map_plain<A, B>(v: &FieldValue<A>) -> FieldValue<B> {
    use FieldValue as V;
    match v {
        V::SFBool(x) => V::SFBool(*x),
        V::SFColor(x) => V::SFColor(*x),
        V::SFFloat(x) => V::SFFloat(*x),
        V::SFImage(x) => V::SFImage(x.clone()),
        V::SFInt32(x) => V::SFInt32(*x),
        V::SFNode(_) => V::SFNode(None),
        V::SFRotation(x) => V::SFRotation(*x),
        V::SFString(x) => V::SFString(x.clone()),
        V::SFTime(x) => V::SFTime(*x),
        V::SFVec2f(x) => V::SFVec2f(*x),
        V::SFVec3f(x) => V::SFVec3f(*x),
        V::MFColor(x) => V::MFColor(x.clone()),
        V::MFFloat(x) => V::MFFloat(x.clone()),
        V::MFInt32(x) => V::MFInt32(x.clone()),
        V::MFNode(_) => V::MFNode(Vec::new()),
        V::MFRotation(x) => V::MFRotation(x.clone()),
        V::MFString(x) => V::MFString(x.clone()),
        V::MFTime(x) => V::MFTime(x.clone()),
        V::MFVec2f(x) => V::MFVec2f(x.clone()),
        V::MFVec3f(x) => V::MFVec3f(x.clone()),
    }
}

/// The value a field of type `t` has when nothing says otherwise (§5: zero, empty, NULL).
pub fn type_default(t: FieldType) -> XValue {
    use FieldType as T;
    use FieldValue as V;
    match t {
        T::SFBool => V::SFBool(false),
        T::SFColor => V::SFColor([0.0; 3]),
        T::SFFloat => V::SFFloat(0.0),
        T::SFImage => V::SFImage(Image::default()),
        T::SFInt32 => V::SFInt32(0),
        T::SFNode => V::SFNode(None),
        T::SFRotation => V::SFRotation([0.0, 0.0, 1.0, 0.0]),
        T::SFString => V::SFString(String::new()),
        T::SFTime => V::SFTime(0.0),
        T::SFVec2f => V::SFVec2f([0.0; 2]),
        T::SFVec3f => V::SFVec3f([0.0; 3]),
        T::MFColor => V::MFColor(Vec::new()),
        T::MFFloat => V::MFFloat(Vec::new()),
        T::MFInt32 => V::MFInt32(Vec::new()),
        T::MFNode => V::MFNode(Vec::new()),
        T::MFRotation => V::MFRotation(Vec::new()),
        T::MFString => V::MFString(Vec::new()),
        T::MFTime => V::MFTime(Vec::new()),
        T::MFVec2f => V::MFVec2f(Vec::new()),
        T::MFVec3f => V::MFVec3f(Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use crate::ast::FieldValue;
    use crate::{load_str, Limits, LoadOptions};
    use std::sync::Arc;

    fn load(s: &str) -> crate::World {
        match load_str(
            "t.wrl",
            &format!("#VRML V2.0 utf8\n{s}"),
            &LoadOptions::default(),
        ) {
            Ok(w) => w,
            Err(e) => panic!("{}", e.render()),
        }
    }

    #[test]
    fn defaults_and_use_sharing() {
        let w =
            load("DEF S Shape { geometry Box { size 1 2 3 } } Group { children [ USE S USE S ] }");
        let s = &w.roots[0];
        assert_eq!(s.def.as_deref(), Some("S"));
        let b = s.sfnode("geometry").unwrap();
        assert_eq!(b.sfvec3f("size", [0.0; 3]), [1.0, 2.0, 3.0]);
        assert!(b.field("size").unwrap().origin.is_some());
        let kids = w.roots[1].mfnode("children");
        assert_eq!(kids.len(), 2);
        assert!(Arc::ptr_eq(&kids[0], s) && Arc::ptr_eq(&kids[1], s));
        // Every field is present, defaults filled in, in schema order.
        let g = &w.roots[1];
        let names: Vec<_> = g.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["children", "bboxCenter", "bboxSize"]);
        assert_eq!(g.sfvec3f("bboxSize", [0.0; 3]), [-1.0, -1.0, -1.0]);
        assert!(g.field("bboxSize").unwrap().origin.is_none());
    }

    #[test]
    fn redef_rebinds() {
        let w = load("DEF A Shape {} DEF A Group {} Group { children USE A }");
        assert_eq!(w.roots[2].mfnode("children")[0].type_name, "Group");
    }

    #[test]
    fn proto_instances() {
        let w = load(
            "PROTO Ball [ field SFFloat r 1 exposedField SFNode look NULL ] {
               Shape { appearance IS look geometry DEF G Sphere { radius IS r } }
             }
             DEF B1 Ball { r 2 look Appearance {} }
             Ball {}",
        );
        assert_eq!(w.roots.len(), 2);
        let b1 = &w.roots[0];
        assert_eq!(b1.type_name, "Shape");
        assert_eq!(b1.def.as_deref(), Some("B1"));
        assert_eq!(b1.scope.as_deref(), Some("Ball:B1"));
        let g = b1.sfnode("geometry").unwrap();
        assert_eq!(g.sffloat("radius", 0.0), 2.0);
        assert_eq!(g.def.as_deref(), Some("G"));
        assert_eq!(g.scope.as_deref(), Some("Ball:B1"));
        assert_eq!(b1.sfnode("appearance").unwrap().type_name, "Appearance");
        let b2 = &w.roots[1];
        assert_eq!(b2.scope.as_deref(), Some("Ball"));
        assert_eq!(b2.sfnode("geometry").unwrap().sffloat("radius", 0.0), 1.0);
        assert!(b2.sfnode("appearance").is_none());
        // Each instance is its own copy.
        assert!(!Arc::ptr_eq(
            b1.sfnode("geometry").unwrap(),
            b2.sfnode("geometry").unwrap()
        ));
    }

    #[test]
    fn nested_protos_and_is_chains() {
        let w = load(
            "PROTO Inner [ field SFVec3f t 0 0 0 ] { Transform { translation IS t } }
             PROTO Outer [ field SFVec3f pos 1 1 1 ] {
               PROTO Local [ field SFFloat s 3 ] { Sphere { radius IS s } }
               Group { children [ Inner { t IS pos } Shape { geometry Local {} } ] }
             }
             DEF O Outer { pos 4 5 6 }",
        );
        let g = &w.roots[0];
        assert_eq!(g.type_name, "Group");
        let kids = g.mfnode("children");
        assert_eq!(kids[0].sfvec3f("translation", [0.0; 3]), [4.0, 5.0, 6.0]);
        assert_eq!(kids[0].scope.as_deref(), Some("Outer:O"));
        assert_eq!(
            kids[1].sfnode("geometry").unwrap().sffloat("radius", 0.0),
            3.0
        );
    }

    #[test]
    fn default_values_see_declaring_scope() {
        let w = load(
            "DEF M Material { diffuseColor 1 1 0 }
             PROTO P [ field SFNode app Appearance { material USE M } ] { Shape { appearance IS app } }
             P {}",
        );
        let m = w.roots[1]
            .sfnode("appearance")
            .and_then(|a| a.sfnode("material"))
            .unwrap();
        assert!(Arc::ptr_eq(m, &w.roots[0]));
    }

    #[test]
    fn scripts_are_kept_with_their_fields() {
        let w = load(
            "DEF S Script { url \"javascript:\" field SFInt32 n 3 eventIn SFBool go field SFNode me USE S }",
        );
        let s = &w.roots[0];
        assert_eq!(s.type_name, "Script");
        assert_eq!(s.sfint32("n", 0), 3);
        assert_eq!(s.get("me"), Some(&FieldValue::SFNode(None)));
        assert!(s.get("go").is_none());
        assert!(w.warnings.iter().any(|d| d.code == "cyclic-use"));
    }

    #[test]
    fn exponential_blow_up_is_bounded() {
        let mut s = String::from("PROTO P0 [] { Group {} }\n");
        for i in 1..30 {
            s.push_str(&format!(
                "PROTO P{i} [] {{ Group {{ children [ P{0} {{}} P{0} {{}} ] }} }}\n",
                i - 1
            ));
        }
        s.push_str("P29 {}");
        let opts = LoadOptions {
            limits: Limits {
                max_nodes: 10_000,
                ..Limits::default()
            },
            ..LoadOptions::default()
        };
        let e = load_str("t.wrl", &format!("#VRML V2.0 utf8\n{s}"), &opts).unwrap_err();
        assert_eq!(e.first().code, "too-many-nodes");
    }

    #[test]
    fn copied_values_are_bounded() {
        let big = "0 ".repeat(1000);
        let mut s = format!(
            "PROTO P0 [ field MFFloat k [ {big} ] ] {{ ScalarInterpolator {{ key IS k }} }}\n"
        );
        for i in 1..12 {
            s.push_str(&format!(
                "PROTO P{i} [] {{ Group {{ children [ P{0} {{}} P{0} {{}} ] }} }}\n",
                i - 1
            ));
        }
        s.push_str("P11 {}");
        let opts = LoadOptions {
            limits: Limits {
                max_expanded_values: 1_000_000,
                ..Limits::default()
            },
            ..LoadOptions::default()
        };
        let e = load_str("t.wrl", &format!("#VRML V2.0 utf8\n{s}"), &opts).unwrap_err();
        assert_eq!(e.first().code, "too-many-values");
    }

    #[test]
    fn combined_nesting_is_bounded() {
        // Each PROTO body nests 150 Groups (within the parse limit) around an instance of
        // the previous PROTO: expanded depth 150 × 20, far over the limit.
        let mut s = String::from("PROTO P0 [] { Group {} }\n");
        for i in 1..20 {
            let open = "Group { children [ ".repeat(150);
            let close = "] } ".repeat(150);
            s.push_str(&format!(
                "PROTO P{i} [] {{ {open} P{} {{}} {close} }}\n",
                i - 1
            ));
        }
        s.push_str("P19 {}");
        let e = load_str(
            "t.wrl",
            &format!("#VRML V2.0 utf8\n{s}"),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.first().code, "too-deep");
    }

    #[test]
    fn x3d_children_of_switch() {
        let w = load("Switch { whichChoice 0 children [ Shape {} ] }");
        assert_eq!(w.roots[0].mfnode("choice").len(), 1);
        assert!(w.warnings.iter().any(|d| d.code == "x3d-field"));
    }

    #[test]
    fn routes_are_kept() {
        let w = load("DEF T TimeSensor {} DEF I PositionInterpolator {} ROUTE T.fraction_changed TO I.set_fraction");
        assert_eq!(w.routes.len(), 1);
        assert_eq!(w.routes[0].to_event.name, "set_fraction");
    }
}
