//! # vrml97 — a reader and writer for VRML97 (ISO/IEC 14772-1:1997)
//!
//! Pipeline: bytes → [`mod@decode`] (gzip detected by content, UTF-8 with or without BOM, CRLF)
//! → lexer → schema-driven parser → [`ast::Document`] (spans everywhere) → expansion
//! (PROTO/EXTERNPROTO instances expanded, `IS` bound, `USE` resolved, ROUTEs type-checked)
//! → [`World`], a tree of built-in nodes ([`graph`]) that the `scene` crate turns into geometry.
//! [`write()`] prints a [`ast::Document`] back so that parse → write → parse is the identity.
//!
//! Errors carry a file, line and column ([`Diagnostic::render`]); no input makes this crate
//! panic, and [`Limits`] bound nesting depth, sizes and PROTO expansion so a hostile file
//! cannot exhaust stack or memory.
//!
//! ## Layout (one concept per file)
//!
//! | module | what | clauses |
//! | --- | --- | --- |
//! | [`mod@decode`] | bytes → text: gzip by magic, BOM, UTF-8 | §4.1, §5.2.1 |
//! | `header` | the `#VRML V2.0 utf8` line | §5.2.1 |
//! | [`lexer`] | tokens, comments, commas as blanks, strings, numbers | §5.1, A.2 |
//! | [`values`] | field values of the twenty types | clause 5 |
//! | [`schema`] | the 54 built-in nodes, node classes, extension fields | clause 6, §4.6.5 |
//! | `parser` | schema-driven recursive descent, DEF/USE, PROTO, IS, ROUTE checks | clause 4, A.3 |
//! | `loader` | EXTERNPROTO URL resolution, files read once | §4.9 |
//! | `expand` | PROTO expansion, IS substitution, USE sharing, defaults | §4.8, §4.6.2 |
//! | [`graph`] | the expanded scene graph: [`XNode`], [`XField`], [`NodeRef`] | |
//! | `writer` | pretty printer that reads back identically | |
//! | `spanless` | [`ast::Spanless`] equality for round-trip tests | |
//!
//! ## Policies where real files and the standard disagree
//!
//! - Unknown node types are skipped with an `unknown-node` warning (errors with
//!   [`LoadOptions::strict`]); DEF names inside them are skipped too, and so are USEs of
//!   them and ROUTEs to them.
//! - Unknown fields on built-in nodes are errors (`unknown-field`), except fields that X3D
//!   or a widely used browser added to that node type ([`schema::is_extension_field`]),
//!   which are skipped with an `extension-field` warning. In `#X3D` files every unknown
//!   field is skipped with a warning.
//! - A file with no header is read with a `missing-header` warning; an `#X3D V3.x utf8`
//!   header is accepted with a warning, its PROFILE/COMPONENT/META/UNIT/IMPORT/EXPORT
//!   statements skipped. In a VRML97 file IMPORT is an error; EXPORT (which only names a
//!   node for importers) is skipped with a warning.
//! - A node `field` bound with IS to an interface `exposedField` (forbidden by the table
//!   of §4.8.3, but common) is accepted with an `is-access-lenient` warning.
//! - PROTO field defaults may USE names DEFined before the PROTO in its enclosing scope;
//!   each default has its own namespace for its own DEFs.
//! - A ROUTE may name an eventOut `x_changed` as `x` and an eventIn `set_x` as `x`.
//! - Invalid UTF-8 is an error (`invalid-utf8`, with its line and column), not replaced,
//!   except inside comments, where the bytes carry no meaning: they are read as U+FFFD with
//!   one `invalid-utf8-comment` warning per file (when the file is read by this crate, as
//!   [`load_path`] does; [`decode()`] stays strict, having no way to warn).
//! - A ROUTE written inside an MFNode list (`children [ … ROUTE a.b TO c.d … ]`, as many
//!   exporters write) is checked like any ROUTE and kept, with a `route-in-list` warning, as
//!   a ROUTE of the body of the node whose field the list is (dropped in a PROTO field
//!   default, which no node holds).
//!
//! ```
//! let world = vrml97::load_str("box.wrl", "#VRML V2.0 utf8\nDEF B Shape { geometry Box {} }",
//!     &vrml97::LoadOptions::default()).unwrap();
//! assert_eq!(world.roots[0].type_name, "Shape");
//! assert_eq!(world.roots[0].def.as_deref(), Some("B"));
//! ```

pub mod ast;
pub mod decode;
pub mod diagnostics;
mod expand;
pub mod graph;
mod header;
pub mod lexer;
mod loader;
mod parser;
pub mod schema;
pub mod source;
mod spanless;
pub mod values;
mod writer;

pub use expand::type_default;

pub use diagnostics::{Diagnostic, Severity};
pub use graph::{NodeRef, XField, XNode, XValue};
pub use source::{FileId, Location, Origin, SourceFile, SourceMap, Span};
pub use writer::fmt_string;

use std::path::Path;

/// Bounds that keep a hostile file from exhausting stack, memory or time.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Largest input after decompression, in bytes.
    pub max_bytes: usize,
    /// Deepest nesting of nodes (and of PROTO instances inside PROTO bodies).
    pub max_depth: usize,
    /// Most expanded nodes in one world (guards against exponential PROTO/USE blow-up).
    pub max_nodes: usize,
    /// Most values in one MF field.
    pub max_values: usize,
    /// Most files read for one world (EXTERNPROTO targets).
    pub max_files: usize,
    /// Most field values (numbers, strings, pixels, …) in the expanded world altogether;
    /// guards against a PROTO with a large default instanced many times.
    pub max_expanded_values: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 512 << 20,
            max_depth: 200,
            max_nodes: 20_000_000,
            max_values: 100_000_000,
            max_files: 256,
            max_expanded_values: 400_000_000,
        }
    }
}

/// How to load a world.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Size and depth bounds.
    pub limits: Limits,
    /// Treat unknown node types as errors instead of skipping them with a warning.
    pub strict: bool,
    /// Read no file but the one given: EXTERNPROTO URLs naming other files stay unresolved
    /// (a warning; their instances are skipped), and the `scene` importer does not follow
    /// `Inline`. For text that comes from users (modification trees sent to a server),
    /// whose file names would be the server's.
    pub sandboxed: bool,
}

/// A loaded world: the parsed main file, every file read for it, and the expanded tree.
#[derive(Debug)]
pub struct World {
    /// Every file read (index 0 is the main file).
    pub sources: SourceMap,
    /// The main file's AST.
    pub document: ast::Document,
    /// The expanded top-level nodes, in file order.
    pub roots: Vec<NodeRef>,
    /// The top-level ROUTEs (type-checked; kept, not run).
    pub routes: Vec<ast::Route>,
    /// Warnings (skipped unknown nodes, unresolved EXTERNPROTOs, …).
    pub warnings: Vec<Diagnostic>,
}

/// Why a load failed: the diagnostics and the files they point into.
#[derive(Debug)]
pub struct LoadError {
    /// Files read so far (for rendering).
    pub sources: SourceMap,
    /// At least one error, first error first; warnings may follow.
    pub diagnostics: Vec<Diagnostic>,
}

impl LoadError {
    /// The first error.
    pub fn first(&self) -> &Diagnostic {
        &self.diagnostics[0]
    }

    /// The first error's location, if it has one.
    pub fn location(&self) -> Option<Location> {
        self.first().origin.map(|o| self.sources.locate(o))
    }

    /// All diagnostics rendered with snippets.
    pub fn render(&self) -> String {
        self.diagnostics
            .iter()
            .map(|d| d.render(&self.sources))
            .collect()
    }
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = self.first();
        match self.location() {
            Some(loc) => write!(f, "{loc}: {}", d.message),
            None => write!(f, "{}", d.message),
        }
    }
}

impl std::error::Error for LoadError {}

/// Decodes raw file bytes into text: gunzips if the content starts with the gzip magic,
/// strips a UTF-8 BOM, and rejects invalid UTF-8 with the offset of the first bad byte.
pub fn decode(bytes: &[u8], limits: &Limits) -> Result<String, String> {
    decode::decode_bytes(bytes, limits).map_err(|e| e.to_string())
}

/// Parses one file's text into an AST without expanding it.
pub fn parse_str(
    name: impl AsRef<Path>,
    text: &str,
    options: &LoadOptions,
) -> Result<(SourceMap, ast::Document, Vec<Diagnostic>), LoadError> {
    loader::parse_only(name.as_ref(), text, options)
}

/// Parses one file's bytes into an AST without expanding it: decoded like a file that
/// [`load_path`] reads (gunzipped, a UTF-8 BOM stripped, invalid UTF-8 inside comments a
/// warning, elsewhere an error).
pub fn parse_bytes(
    name: impl AsRef<Path>,
    bytes: &[u8],
    options: &LoadOptions,
) -> Result<(SourceMap, ast::Document, Vec<Diagnostic>), LoadError> {
    loader::parse_bytes_only(name.as_ref(), bytes, options)
}

/// Reads, parses and expands a world from a file. EXTERNPROTO URLs are resolved relative to
/// the file's folder.
pub fn load_path(path: impl AsRef<Path>, options: &LoadOptions) -> Result<World, LoadError> {
    loader::load(path.as_ref(), None, options)
}

/// Parses and expands a world from text; `name` is used in messages and to resolve relative
/// EXTERNPROTO URLs.
pub fn load_str(
    name: impl AsRef<Path>,
    text: &str,
    options: &LoadOptions,
) -> Result<World, LoadError> {
    loader::load(name.as_ref(), Some(text), options)
}

/// Prints a document as VRML97 text; parsing the output gives a spanless-equal document.
pub fn write(document: &ast::Document) -> String {
    writer::write_document(document)
}
