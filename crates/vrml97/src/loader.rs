//! Loading a world: the main file, then every file its EXTERNPROTOs name (ISO/IEC 14772-1
//! §4.9: URLs tried in order, relative to the declaring file, `#Name` choosing a PROTO and
//! no fragment meaning the file's first PROTO; the interfaces must agree, §4.9.2), then
//! expansion. Each file is read once, so self-references and cycles terminate, and at most
//! [`crate::Limits::max_files`] files are read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::ast::*;
use crate::decode::{decode_lenient, DecodeError, Decoded};
use crate::diagnostics::{Diagnostic, Severity};
use crate::expand::{Expander, ExternKey, ExternTarget};
use crate::parser::{builtin_urn, parse_document};
use crate::source::{FileId, Origin, SourceFile, SourceMap, Span};
use crate::{LoadError, LoadOptions, World};

struct Loader<'o> {
    opts: &'o LoadOptions,
    sources: SourceMap,
    docs: Vec<Option<Document>>,
    by_path: HashMap<PathBuf, FileId>,
    warnings: Vec<Diagnostic>,
}

impl Loader<'_> {
    fn fail(self, mut d: Vec<Diagnostic>) -> LoadError {
        d.extend(self.warnings);
        LoadError {
            sources: self.sources,
            diagnostics: d,
        }
    }

    /// Adds decoded text (or the decoding failure) as a file and parses it.
    fn add_text(
        &mut self,
        path: &Path,
        decoded: Result<Decoded, DecodeError>,
    ) -> Result<FileId, Vec<Diagnostic>> {
        let (decoded, decode_err) = match decoded {
            Ok(d) => {
                let invalid = d.invalid.map(|(offset, at)| {
                    let e = DecodeError::Utf8 {
                        offset,
                        lossy: String::new(),
                    };
                    (e, at)
                });
                (d, invalid)
            }
            Err(e) => (Decoded::from(String::new()), Some((e, 0))),
        };
        let id = self.sources.add(SourceFile::new(path, decoded.text));
        self.docs.push(None);
        let origin = |at: usize| {
            Some(Origin {
                file: id,
                span: Span::new(at, at + 1),
            })
        };
        if let Some((e, at)) = decode_err {
            return Err(vec![Diagnostic::error(e.code(), e.to_string(), origin(at))]);
        }
        if let Some(&first) = decoded.in_comments.first() {
            self.warnings.push(Diagnostic::warning(
                "invalid-utf8-comment",
                format!(
                    "invalid UTF-8 in {} comment{} (the first here) read as U+FFFD; comment bytes carry no meaning",
                    decoded.comments,
                    if decoded.comments == 1 { "" } else { "s" }
                ),
                origin(first),
            ));
        }
        let text = &self.sources.get(id).text;
        match parse_document(text, id, self.opts) {
            Ok((doc, w)) => {
                self.warnings.extend(w);
                if let Some(slot) = self.docs.get_mut(id.0 as usize) {
                    *slot = Some(doc);
                }
                Ok(id)
            }
            Err((e, w)) => {
                let mut v = vec![e];
                v.extend(w);
                Err(v)
            }
        }
    }

    fn read(&mut self, path: &Path) -> Result<FileId, Vec<Diagnostic>> {
        let text = match std::fs::read(path) {
            Ok(bytes) => decode_lenient(&bytes, &self.opts.limits),
            Err(e) => {
                return Err(vec![Diagnostic::error(
                    "io",
                    format!("cannot read {}: {e}", path.display()),
                    None,
                )])
            }
        };
        self.add_text(path, text)
    }

    /// Resolves the EXTERNPROTOs of every file read, reading the files they name.
    fn resolve_all(&mut self) -> Result<HashMap<ExternKey, ExternTarget>, Vec<Diagnostic>> {
        let mut map = HashMap::new();
        let mut next = 0usize;
        while next < self.docs.len() {
            let file = FileId(next as u32);
            next += 1;
            let mut decls = Vec::new();
            if let Some(Some(doc)) = self.docs.get(file.0 as usize) {
                collect_externs(&doc.statements, &mut decls);
            }
            for d in decls {
                let t = self.resolve(file, &d)?;
                map.insert((file, d.span.start), t);
            }
        }
        Ok(map)
    }

    fn resolve(
        &mut self,
        file: FileId,
        d: &ExternProtoDecl,
    ) -> Result<ExternTarget, Vec<Diagnostic>> {
        let origin = Some(Origin {
            file,
            span: d.name.span,
        });
        let base = self
            .sources
            .get(file)
            .path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let mut tried = Vec::new();
        for url in &d.urls {
            if let Some(s) = builtin_urn(url) {
                let ok = d.interface.iter().all(|i| {
                    s.member(&i.name.name)
                        .is_some_and(|(_, t)| t == i.field_type)
                });
                if ok {
                    return Ok(ExternTarget::Builtin(s));
                }
                tried.push(format!("{url} (built-in interface differs)"));
                continue;
            }
            let lower = url.to_ascii_lowercase();
            if lower.starts_with("urn:") || (url.contains("://") && !lower.starts_with("file:")) {
                tried.push(format!("{url} (not a local file)"));
                continue;
            }
            let (path_part, frag) = match url.split_once('#') {
                Some((p, f)) => (p, Some(f)),
                None => (url.as_str(), None),
            };
            let path_part = path_part
                .strip_prefix("file://")
                .or_else(|| path_part.strip_prefix("file:"))
                .unwrap_or(path_part);
            if self.opts.sandboxed && !path_part.is_empty() {
                tried.push(format!("{url} (file access disabled)"));
                continue;
            }
            let target = if path_part.is_empty() {
                Some(file)
            } else {
                let p = base.join(path_part);
                match std::fs::canonicalize(&p) {
                    Err(_) => None,
                    Ok(canon) => match self.by_path.get(&canon) {
                        Some(id) => Some(*id),
                        None if self.sources.files().len() >= self.opts.limits.max_files => {
                            tried.push(format!("{url} (Limits::max_files reached)"));
                            continue;
                        }
                        None => {
                            let id = self.read(&p)?;
                            self.by_path.insert(canon, id);
                            Some(id)
                        }
                    },
                }
            };
            let Some(tf) = target else {
                tried.push(format!("{url} (no such file)"));
                continue;
            };
            let Some(Some(doc)) = self.docs.get(tf.0 as usize) else {
                continue;
            };
            let proto = doc.statements.iter().find_map(|s| match s {
                Statement::Proto(p) if frag.is_none_or(|f| f == p.name.name) => Some(p),
                _ => None,
            });
            let Some(proto) = proto else {
                tried.push(format!("{url} (no such PROTO in that file)"));
                continue;
            };
            for i in &d.interface {
                let m = proto.interface.iter().find(|p| p.name.name == i.name.name);
                let ok = m.is_some_and(|m| m.field_type == i.field_type && m.access == i.access);
                if !ok {
                    let mut diag = Diagnostic::error(
                        "externproto-mismatch",
                        format!(
                            "EXTERNPROTO {} declares {} {} {}, which PROTO {} in {url} does not declare alike",
                            d.name.name,
                            i.access.keyword(),
                            i.field_type.name(),
                            i.name.name,
                            proto.name.name
                        ),
                        Some(Origin { file, span: i.span }),
                    );
                    if let Some(m) = m {
                        diag = diag.with_note(
                            Origin {
                                file: tf,
                                span: m.span,
                            },
                            "declared here",
                        );
                    }
                    return Err(vec![diag]);
                }
            }
            return Ok(ExternTarget::Proto {
                file: tf,
                name: proto.name.name.clone(),
            });
        }
        self.warnings.push(Diagnostic::warning(
            "unresolved-externproto",
            format!(
                "EXTERNPROTO {}: no URL could be resolved ({}); its instances are skipped",
                d.name.name,
                if tried.is_empty() {
                    "no URLs".to_string()
                } else {
                    tried.join(", ")
                }
            ),
            origin,
        ));
        Ok(ExternTarget::Unresolved)
    }
}

/// Every EXTERNPROTO declaration in a list of statements, at any depth.
fn collect_externs(stmts: &[Statement], out: &mut Vec<ExternProtoDecl>) {
    for s in stmts {
        match s {
            Statement::ExternProto(e) => out.push(e.clone()),
            Statement::Proto(p) => {
                for i in &p.interface {
                    if let Some(FieldRhs::Value(v)) = &i.value {
                        collect_in_value(v, out);
                    }
                }
                collect_externs(&p.body, out);
            }
            Statement::Node(n) => collect_in_node(n, out),
            Statement::Route(_) => {}
        }
    }
}

fn collect_in_node(n: &NodeStatement, out: &mut Vec<ExternProtoDecl>) {
    if let NodeStatement::Node(n) = n {
        collect_externs(&n.protos, out);
        for f in &n.fields {
            if let FieldRhs::Value(v) = &f.value {
                collect_in_value(v, out);
            }
        }
        for d in &n.script_interface {
            if let Some(FieldRhs::Value(v)) = &d.value {
                collect_in_value(v, out);
            }
        }
    }
}

fn collect_in_value(v: &FieldValue<NodeStatement>, out: &mut Vec<ExternProtoDecl>) {
    match v {
        FieldValue::SFNode(Some(n)) => collect_in_node(n, out),
        FieldValue::MFNode(list) => list.iter().for_each(|n| collect_in_node(n, out)),
        _ => {}
    }
}

/// Routes written at the top level of the main file or in its (non-PROTO) node bodies.
fn collect_routes(stmts: &[Statement], out: &mut Vec<Route>) {
    fn in_node(n: &NodeStatement, out: &mut Vec<Route>) {
        if let NodeStatement::Node(n) = n {
            out.extend(n.routes.iter().cloned());
            for f in &n.fields {
                match &f.value {
                    FieldRhs::Value(FieldValue::SFNode(Some(c))) => in_node(c, out),
                    FieldRhs::Value(FieldValue::MFNode(list)) => {
                        list.iter().for_each(|c| in_node(c, out))
                    }
                    _ => {}
                }
            }
        }
    }
    for s in stmts {
        match s {
            Statement::Route(r) => out.push(r.clone()),
            Statement::Node(n) => in_node(n, out),
            _ => {}
        }
    }
}

/// Runs `f` on a thread whose stack fits `max_depth` levels of recursive descent (parsing
/// and expansion recurse once per nesting level), or on this thread if none can be made.
fn with_stack<T: Send>(max_depth: usize, f: impl FnOnce() -> T + Send) -> T {
    let size = (8usize << 20)
        .saturating_add(max_depth.saturating_mul(48 << 10))
        .min(2 << 30);
    let cell = std::sync::Mutex::new(Some(f));
    let take = || cell.lock().ok().and_then(|mut g| g.take());
    let out = std::thread::scope(|s| {
        let spawned = std::thread::Builder::new()
            .name("vrml97-load".into())
            .stack_size(size)
            .spawn_scoped(s, || take().map(|f| f()));
        match spawned.map(|h| h.join()) {
            Ok(Ok(v)) => v,
            Ok(Err(panic)) => std::panic::resume_unwind(panic),
            Err(_) => None,
        }
    });
    match out {
        Some(v) => v,
        None => match take() {
            Some(f) => f(),
            None => unreachable!("the load closure was taken but did not run"),
        },
    }
}

/// Loads a world whose main file has the given path; `text` is its decoded text when it
/// does not come from disk.
pub(crate) fn load(
    path: &Path,
    text: Option<&str>,
    opts: &LoadOptions,
) -> Result<World, LoadError> {
    with_stack(opts.limits.max_depth, || load_here(path, text, opts))
}

fn load_here(path: &Path, text: Option<&str>, opts: &LoadOptions) -> Result<World, LoadError> {
    let mut l = Loader {
        opts,
        sources: SourceMap::new(),
        docs: Vec::new(),
        by_path: HashMap::new(),
        warnings: Vec::new(),
    };
    let main = match text {
        Some(t) => {
            let r = if t.len() > opts.limits.max_bytes {
                Err(DecodeError::TooLarge(opts.limits.max_bytes))
            } else {
                Ok(Decoded::from(t.to_string()))
            };
            l.add_text(path, r)
        }
        None => l.read(path),
    };
    let main = match main {
        Ok(id) => id,
        Err(d) => return Err(l.fail(d)),
    };
    if let Ok(c) = std::fs::canonicalize(path) {
        l.by_path.insert(c, main);
    }
    let externs = match l.resolve_all() {
        Ok(m) => m,
        Err(d) => return Err(l.fail(d)),
    };
    let (roots, xwarn) = {
        let mut x = Expander::new(&l.docs, &externs, &opts.limits);
        let r = x.expand_file(main);
        (r, x.warnings)
    };
    l.warnings.extend(xwarn);
    let roots = match roots {
        Ok(r) => r,
        Err(d) => return Err(l.fail(vec![d])),
    };
    let document = l
        .docs
        .get_mut(main.0 as usize)
        .and_then(Option::take)
        .unwrap_or(Document {
            header: Header {
                version: "V2.0".into(),
                encoding: "utf8".into(),
                comment: String::new(),
            },
            statements: Vec::new(),
        });
    let mut routes = Vec::new();
    collect_routes(&document.statements, &mut routes);
    debug_assert!(l.warnings.iter().all(|w| w.severity == Severity::Warning));
    Ok(World {
        sources: l.sources,
        document,
        roots,
        routes,
        warnings: l.warnings,
    })
}

/// Parses text only (no EXTERNPROTO files, no expansion).
pub(crate) fn parse_only(
    path: &Path,
    text: &str,
    opts: &LoadOptions,
) -> Result<(SourceMap, Document, Vec<Diagnostic>), LoadError> {
    let decoded = if text.len() > opts.limits.max_bytes {
        Err(DecodeError::TooLarge(opts.limits.max_bytes))
    } else {
        Ok(Decoded::from(text.to_string()))
    };
    with_stack(opts.limits.max_depth, || parse_here(path, decoded, opts))
}

/// Parses a file's bytes only (no EXTERNPROTO files, no expansion), decoded as
/// [`Loader::read`] decodes them (gzip, invalid UTF-8 in comments a warning).
pub(crate) fn parse_bytes_only(
    path: &Path,
    bytes: &[u8],
    opts: &LoadOptions,
) -> Result<(SourceMap, Document, Vec<Diagnostic>), LoadError> {
    let decoded = decode_lenient(bytes, &opts.limits);
    with_stack(opts.limits.max_depth, || parse_here(path, decoded, opts))
}

fn parse_here(
    path: &Path,
    decoded: Result<Decoded, DecodeError>,
    opts: &LoadOptions,
) -> Result<(SourceMap, Document, Vec<Diagnostic>), LoadError> {
    let mut l = Loader {
        opts,
        sources: SourceMap::new(),
        docs: Vec::new(),
        by_path: HashMap::new(),
        warnings: Vec::new(),
    };
    match l.add_text(path, decoded) {
        Ok(id) => {
            let doc = l.docs.get_mut(id.0 as usize).and_then(Option::take);
            match doc {
                Some(doc) => Ok((l.sources, doc, l.warnings)),
                None => Err(l.fail(vec![Diagnostic::error("internal", "no document", None)])),
            }
        }
        Err(d) => Err(l.fail(d)),
    }
}

#[cfg(test)]
mod tests {
    use crate::{load_path, LoadOptions};
    use std::path::PathBuf;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vrml97-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn externproto_from_file_fragment_and_first() {
        let d = dir("extern");
        std::fs::create_dir_all(d.join("lib")).unwrap();
        std::fs::write(
            d.join("lib/protos.wrl"),
            "#VRML V2.0 utf8\nPROTO Helper [ field SFFloat r 1 ] { Sphere { radius IS r } }\n\
             PROTO Ball [ field SFFloat size 2 ] { Shape { geometry Helper { r IS size } } }\n",
        )
        .unwrap();
        std::fs::write(
            d.join("main.wrl"),
            "#VRML V2.0 utf8\n\
             EXTERNPROTO Ball [ field SFFloat size ] [ \"missing.wrl\" \"lib/protos.wrl#Ball\" ]\n\
             EXTERNPROTO First [ field SFFloat r ] \"lib/protos.wrl\"\n\
             EXTERNPROTO Tf [ field MFNode children field SFVec3f translation ] \"urn:web3d:vrml97:node:Transform\"\n\
             Ball { size 5 }\nBall {}\nShape { geometry First { r 7 } }\nTf { translation 1 2 3 }\n",
        )
        .unwrap();
        let w = load_path(d.join("main.wrl"), &LoadOptions::default()).unwrap();
        assert_eq!(w.sources.files().len(), 2);
        assert_eq!(w.roots.len(), 4);
        let r = |i: usize| {
            w.roots[i]
                .sfnode("geometry")
                .unwrap()
                .sffloat("radius", 0.0)
        };
        assert_eq!(r(0), 5.0);
        assert_eq!(r(1), 2.0);
        assert_eq!(r(2), 7.0);
        assert_eq!(w.roots[3].type_name, "Transform");
        assert_eq!(w.roots[3].sfvec3f("translation", [0.0; 3]), [1.0, 2.0, 3.0]);
        // Nodes from the other file point into it.
        assert_eq!(w.roots[0].origin.file.0, 1);
    }

    #[test]
    fn unresolved_cycles_and_mismatches() {
        let d = dir("cycle");
        std::fs::write(
            d.join("a.wrl"),
            "#VRML V2.0 utf8\nEXTERNPROTO B [ ] \"b.wrl#B\"\nPROTO A [ ] { Group { children B {} } }\n\
             EXTERNPROTO U [ ] [ \"urn:x:y\" \"nothere.wrl\" ]\nA {}\nU {}\n",
        )
        .unwrap();
        std::fs::write(
            d.join("b.wrl"),
            "#VRML V2.0 utf8\nEXTERNPROTO A [ ] \"a.wrl#A\"\nPROTO B [ ] { Group { } }\n",
        )
        .unwrap();
        let w = load_path(d.join("a.wrl"), &LoadOptions::default()).unwrap();
        assert_eq!(w.sources.files().len(), 2);
        assert_eq!(w.roots.len(), 1);
        assert!(w
            .warnings
            .iter()
            .any(|d| d.code == "unresolved-externproto"));

        std::fs::write(
            d.join("c.wrl"),
            "#VRML V2.0 utf8\nEXTERNPROTO B [ field SFInt32 x ] \"b.wrl#B\"\n",
        )
        .unwrap();
        let e = load_path(d.join("c.wrl"), &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "externproto-mismatch");

        // A file that names itself, recursively: terminates with a depth error.
        std::fs::write(
            d.join("self.wrl"),
            "#VRML V2.0 utf8\nEXTERNPROTO S [ ] \"self.wrl#P\"\nPROTO P [ ] { Group { children S {} } }\nP {}\n",
        )
        .unwrap();
        let e = load_path(d.join("self.wrl"), &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "too-deep");
    }

    #[test]
    fn decode_errors_have_locations() {
        let d = dir("decode");
        std::fs::write(
            d.join("bad.wrl"),
            b"#VRML V2.0 utf8\nWorldInfo { title \"\x82\xa0\" }\n",
        )
        .unwrap();
        let e = load_path(d.join("bad.wrl"), &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "invalid-utf8");
        let loc = e.location().unwrap();
        assert_eq!((loc.line, loc.column), (2, 20));
        std::fs::write(d.join("gz.wrl"), b"\x1f\x8b\x08\x00garbage").unwrap();
        let e = load_path(d.join("gz.wrl"), &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "corrupt-gzip");
        let e = load_path(d.join("none.wrl"), &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "io");
    }
}
