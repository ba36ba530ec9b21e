//! MGF entities → the description (see the `description` module): the contexts, transforms
//! (arrays included), includes and primitives of MGF 2.0 resolved, with `file:line:col`
//! errors. Files come from a [`Loader`]; the parser does no I/O.

mod contexts;
mod geometry;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use glam::{DMat4, DVec3};

use crate::error::Error;

use super::color::Color;
use super::description::{At, Item, MgfMaterial, Sink};
use super::lexer::{self, parse_f64, Entity, Word};
use super::loader::Loader;
use super::options::{Options, Stats};
use super::xform::{self, Op};

/// Limits that keep hostile input (huge arrays, include loops) from running away.
const MAX_STEPS: u64 = 20_000_000;
const MAX_POLYGONS: usize = crate::vrml::MAX_POLYGONS;
const MAX_INCLUDE_DEPTH: usize = 64;
const MAX_INSTANCES: i64 = 1_000_000;
const MAX_FILE_BYTES: u64 = 1 << 30;

/// One file read, with its entities.
struct FileData {
    uid: usize,
    path: Rc<Path>,
    dir: PathBuf,
    text: String,
    entities: Vec<Entity>,
}

#[derive(Clone, Copy, Debug)]
struct VertexCtx {
    p: DVec3,
    /// Unit normal, or zero for none.
    n: DVec3,
    /// Identity for RenderPark's vertex sharing; new on every change.
    id: u64,
}

impl VertexCtx {
    const ZERO: VertexCtx = VertexCtx {
        p: DVec3::ZERO,
        n: DVec3::ZERO,
        id: 0,
    };
}

/// Where an array instance restarts: the file and the entity index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Restart {
    file: usize,
    entity: usize,
}

struct XfFrame {
    ops: Vec<Op>,
    dims: Vec<i64>,
    index: Vec<i64>,
    /// This frame's total (enclosing frames included).
    m: DMat4,
    rev: bool,
    restart: Restart,
    /// The run (file reading) that opened it.
    owner: u64,
    /// Objects open before the array instance object was opened.
    obj_depth: usize,
}

enum Flow {
    Next,
    Jump(usize),
}

/// The parser's state: files read, the current contexts and the transform stack.
struct Parser<'a> {
    out: &'a mut dyn Sink,
    loader: &'a mut dyn Loader,
    /// What was read: files, entities, faces, primitives.
    stats: Stats,
    nq: usize,
    files: HashMap<PathBuf, Rc<FileData>>,
    file_uid: usize,
    run_id: u64,
    depth: usize,
    steps: u64,
    next_id: u64,
    colors: HashMap<String, Color>,
    color_cur: Option<String>,
    color_unnamed: Color,
    mats: HashMap<String, MgfMaterial>,
    mat_cur: Option<Rc<str>>,
    mat_unnamed: MgfMaterial,
    verts: HashMap<String, VertexCtx>,
    vert_cur: Option<String>,
    vert_unnamed: VertexCtx,
    xf: Vec<XfFrame>,
    /// Objects open in the output (the builder keeps the objects themselves).
    open_objects: usize,
}

/// Parses the MGF `text` of the file at `path` into `out`, reading includes from `loader`.
/// Returns what was read (files, entities, faces, primitives; the other counts are the
/// builder's).
pub(crate) fn parse(
    path: &Path,
    text: &str,
    options: &Options,
    loader: &mut dyn Loader,
    out: &mut dyn Sink,
) -> Result<Stats, Error> {
    let mut p = Parser {
        out,
        loader,
        stats: Stats::default(),
        nq: options.nqcdivs.clamp(1, 1024),
        files: HashMap::new(),
        file_uid: 0,
        run_id: 0,
        depth: 0,
        steps: 0,
        next_id: 1,
        colors: HashMap::new(),
        color_cur: None,
        color_unnamed: Color::default(),
        mats: HashMap::new(),
        mat_cur: None,
        mat_unnamed: MgfMaterial::new(0),
        verts: HashMap::new(),
        vert_cur: None,
        vert_unnamed: VertexCtx::ZERO,
        xf: Vec::new(),
        open_objects: 0,
    };
    let file = p.add_file(path.to_path_buf(), text);
    p.stats.files += 1;
    let run = p.next_run();
    p.run(&file, 0, run)?;
    Ok(p.stats)
}

fn at(file: &FileData, w: &Word) -> At {
    At {
        path: file.path.clone(),
        line: w.line,
        column: w.column,
    }
}

fn loc(file: &FileData, w: &Word) -> String {
    format!("{}:{}:{}", file.path.display(), w.line, w.column)
}

fn err(file: &FileData, w: &Word, message: impl Into<String>) -> Error {
    let message = message.into();
    let mut e = Error::at(
        file.path.to_path_buf(),
        w.line as usize,
        w.column as usize,
        &*message,
    );
    if let Some(src) = file.text.split('\n').nth(w.line as usize - 1) {
        let src = src.trim_end_matches('\r');
        let pad: String = src
            .chars()
            .take(w.column as usize - 1)
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        e.rendered = format!(
            "{}:{}:{}: {}\n  | {}\n  | {}^",
            file.path.display(),
            w.line,
            w.column,
            message,
            src,
            pad
        );
    }
    e
}

impl Parser<'_> {
    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    fn next_run(&mut self) -> u64 {
        self.run_id += 1;
        self.run_id
    }

    fn add_file(&mut self, path: PathBuf, text: &str) -> Rc<FileData> {
        self.file_uid += 1;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let f = Rc::new(FileData {
            uid: self.file_uid,
            path: Rc::from(path.as_path()),
            dir,
            text: text.to_string(),
            entities: lexer::entities(text),
        });
        self.files.insert(path, f.clone());
        f
    }

    fn counted(&mut self, code: &'static str, message: String, location: String) {
        self.out.item(Item::Counted {
            code,
            message,
            location,
        });
    }

    fn warn(&mut self, code: &'static str, message: impl Into<String>, location: Option<String>) {
        self.out.item(Item::Warn {
            code,
            message: message.into(),
            location,
        });
    }

    // ---- running files -------------------------------------------------------------

    fn run(&mut self, file: &Rc<FileData>, start: usize, run: u64) -> Result<(), Error> {
        let mut idx = start;
        while idx < file.entities.len() {
            self.steps += 1;
            if self.steps > MAX_STEPS || self.out.polygons() > MAX_POLYGONS {
                return Err(err(
                    file,
                    &file.entities[idx].words[0],
                    "expected a scene of reasonable size: array or include expansion exceeds \
                     the reader's limits",
                ));
            }
            match self.entity(file, idx, run)? {
                Flow::Next => idx += 1,
                Flow::Jump(j) => idx = j,
            }
        }
        // Close transforms this file left open (MGF requires balance, §2.2.2).
        let mut open = 0;
        while self.xf.last().is_some_and(|f| f.owner == run) {
            self.pop_xf_frame();
            open += 1;
        }
        if open > 0 {
            self.warn(
                "unbalanced-context",
                format!("{open} xf context(s) left open at the end of the file"),
                Some(file.path.display().to_string()),
            );
        }
        Ok(())
    }

    fn entity(&mut self, file: &Rc<FileData>, idx: usize, run: u64) -> Result<Flow, Error> {
        self.stats.entities += 1;
        let e = &file.entities[idx];
        let w = &e.words;
        let args = &w[1..];
        match e.keyword() {
            "o" => self.o_entity(file, e)?,
            "xf" => {
                if args.is_empty() {
                    return self.end_xf(file, &w[0], run);
                }
                let ops = xform::parse(args)
                    .map_err(|(i, m)| err(file, &args[i.min(args.len() - 1)], m))?;
                self.check_instances(file, &w[0], &ops)?;
                let restart = Restart {
                    file: file.uid,
                    entity: idx + 1,
                };
                self.push_xf(ops, restart, run);
            }
            "i" => self.include(file, e)?,
            "ies" => self.counted(
                "unsupported-entity",
                "`ies` luminaires are not supported yet; ignored".into(),
                loc(file, &w[0]),
            ),
            "c" => self.c_entity(file, e)?,
            "cxy" | "cspec" | "cct" | "cmix" => self.colour_entity(file, e)?,
            "m" => self.m_entity(file, e)?,
            "sides" | "rd" | "td" | "ed" | "rs" | "ts" | "ir" => self.material_entity(file, e)?,
            "v" => self.v_entity(file, e)?,
            "p" | "n" => self.point_entity(file, e)?,
            "f" => self.f_entity(file, e)?,
            "fh" => self.fh_entity(file, e)?,
            "sph" | "cyl" | "cone" | "ring" | "torus" | "prism" => self.primitive(file, e)?,
            kw => {
                let message = format!("unknown entity `{kw}` ignored");
                self.counted("unknown-entity", message, loc(file, &w[0]));
            }
        }
        Ok(Flow::Next)
    }

    /// `o name` opens an object, `o` closes the innermost one.
    fn o_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let w = &e.words;
        let args = &w[1..];
        match args.len() {
            0 => {
                self.out.item(Item::Close {
                    at: loc(file, &w[0]),
                });
                self.open_objects = self.open_objects.saturating_sub(1);
            }
            1 => {
                self.out.item(Item::Open {
                    name: args[0].text.to_string(),
                    source: "MGF o",
                    at: Some(loc(file, &w[0])),
                });
                self.open_objects += 1;
            }
            _ => {
                return Err(err(
                    file,
                    &args[1],
                    "expected at most one object name after `o`",
                ))
            }
        }
        Ok(())
    }

    fn nargs(&self, file: &FileData, e: &Entity, n: usize) -> Result<(), Error> {
        let got = e.words.len() - 1;
        if got == n {
            return Ok(());
        }
        let at = if got > n {
            &e.words[n + 1]
        } else {
            &e.words[got]
        };
        Err(err(
            file,
            at,
            format!(
                "expected {n} argument(s) after `{}`, found {got}",
                e.keyword()
            ),
        ))
    }

    fn num(&self, file: &FileData, w: &Word, what: &str) -> Result<f64, Error> {
        parse_f64(&w.text).ok_or_else(|| {
            err(
                file,
                w,
                format!("expected {what} (a number), found `{}`", w.text),
            )
        })
    }

    // ---- transforms ----------------------------------------------------------------

    /// Refuses arrays whose instances (with the enclosing arrays) exceed the limit.
    fn check_instances(&self, file: &FileData, at: &Word, ops: &[Op]) -> Result<(), Error> {
        let mut total: i64 = 1;
        let dims: Vec<i64> = self
            .xf
            .iter()
            .flat_map(|f| f.dims.iter().copied())
            .chain(xform::array_dims(ops))
            .collect();
        for d in dims {
            total = total.saturating_mul(d.max(1));
        }
        if total > MAX_INSTANCES {
            return Err(err(
                file,
                at,
                format!("expected at most {MAX_INSTANCES} array instances in all (the reader's limit), found {total}"),
            ));
        }
        Ok(())
    }

    fn push_xf(&mut self, ops: Vec<Op>, restart: Restart, owner: u64) {
        let dims = xform::array_dims(&ops);
        let index = vec![0; dims.len()];
        let mut f = XfFrame {
            ops,
            dims,
            index,
            m: DMat4::IDENTITY,
            rev: false,
            restart,
            owner,
            obj_depth: self.open_objects,
        };
        self.compute_frame(&mut f);
        let arrays = !f.dims.is_empty();
        self.xf.push(f);
        if arrays {
            self.open_instance_object();
        }
    }

    fn compute_frame(&self, f: &mut XfFrame) {
        let (m, s) = xform::compute(&f.ops, &f.index);
        let (pm, prev) = self
            .xf
            .last()
            .map_or((DMat4::IDENTITY, false), |p| (p.m, p.rev));
        f.m = pm * m;
        f.rev = (s < 0.0) ^ prev;
    }

    /// The array instance object `a<i>.<j>…` (as the MGF parser names instances).
    fn open_instance_object(&mut self) {
        let Some(f) = self.xf.last() else { return };
        let idx: Vec<String> = f.index.iter().map(|i| i.to_string()).collect();
        self.out.item(Item::Open {
            name: format!("a{}", idx.join(".")),
            source: "MGF xf -a",
            at: None,
        });
        self.open_objects += 1;
    }

    /// Closes the objects opened since `depth` (a transform frame ends).
    fn close_to(&mut self, depth: usize) {
        self.out.item(Item::CloseTo { depth });
        self.open_objects = self.open_objects.min(depth);
    }

    /// Ends the current array instance of the top frame: Some(restart) for the next
    /// instance, or None after popping the frame.
    fn next_instance(&mut self) -> Option<Restart> {
        let Some(mut f) = self.xf.pop() else {
            // Callers check that a frame is open; without one the shape run still ends.
            self.close_to(self.open_objects);
            return None;
        };
        self.close_to(f.obj_depth);
        let mut more = false;
        for k in (0..f.dims.len()).rev() {
            f.index[k] += 1;
            if f.index[k] < f.dims[k] {
                more = true;
                break;
            }
            f.index[k] = 0;
        }
        if !more {
            return None;
        }
        self.compute_frame(&mut f);
        let restart = f.restart;
        self.xf.push(f);
        self.open_instance_object();
        Some(restart)
    }

    fn pop_xf_frame(&mut self) {
        match self.xf.pop() {
            Some(f) => self.close_to(f.obj_depth),
            None => self.close_to(self.open_objects),
        }
    }

    fn end_xf(&mut self, file: &FileData, w: &Word, run: u64) -> Result<Flow, Error> {
        if self.xf.last().is_none_or(|f| f.owner != run) {
            self.warn(
                "unbalanced-context",
                "`xf` end without a transform opened in this file; ignored",
                Some(loc(file, w)),
            );
            return Ok(Flow::Next);
        }
        match self.next_instance() {
            Some(r) if r.file == file.uid => Ok(Flow::Jump(r.entity)),
            Some(_) => Err(err(
                file,
                w,
                "expected the array transform to end in its own file",
            )),
            None => Ok(Flow::Next),
        }
    }

    fn xform(&self, p: DVec3) -> DVec3 {
        match self.xf.last() {
            Some(f) => f.m.transform_point3(p),
            None => p,
        }
    }

    fn rev(&self) -> bool {
        self.xf.last().is_some_and(|f| f.rev)
    }

    // ---- includes ------------------------------------------------------------------

    /// The file an `i` entity names, read through the loader (once per path).
    fn included_file(&mut self, file: &FileData, name: &Word) -> Result<Rc<FileData>, Error> {
        // "It is illegal to specify a pathname relative to the root directory" (`i` page).
        let rel = Path::new(&*name.text);
        if rel.has_root() || rel.is_absolute() {
            return Err(err(
                file,
                name,
                format!(
                    "expected a path relative to the including file, found `{}`",
                    name.text
                ),
            ));
        }
        let path = file.dir.join(rel);
        if let Some(f) = self.files.get(&path) {
            return Ok(f.clone());
        }
        if !self.loader.is_regular(&path, MAX_FILE_BYTES) {
            return Err(err(
                file,
                name,
                format!(
                    "expected a regular MGF file of at most {MAX_FILE_BYTES} bytes: {}",
                    path.display()
                ),
            ));
        }
        let bytes = self.loader.read(&path).map_err(|e| {
            err(
                file,
                name,
                format!(
                    "expected a readable MGF file, cannot open {}: {e}",
                    path.display()
                ),
            )
        })?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        Ok(self.add_file(path, &text))
    }

    fn include(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let w = &e.words;
        let Some(name) = w.get(1) else {
            return Err(err(file, &w[0], "expected a file name after `i`"));
        };
        if self.depth >= MAX_INCLUDE_DEPTH {
            return Err(err(
                file,
                name,
                "expected includes nested less deeply (an include cycle?)",
            ));
        }
        let inc = self.included_file(file, name)?;
        self.stats.files += 1;
        self.depth += 1;
        let result = self.run_included(file, e, &inc);
        self.depth -= 1;
        result
    }

    /// Runs an included file, once or once per instance of the transform the `i` gives.
    fn run_included(
        &mut self,
        file: &FileData,
        e: &Entity,
        inc: &Rc<FileData>,
    ) -> Result<(), Error> {
        let w = &e.words;
        if w.len() <= 2 {
            let run = self.next_run();
            return self.run(inc, 0, run);
        }
        let args = &w[2..];
        let ops =
            xform::parse(args).map_err(|(i, m)| err(file, &args[i.min(args.len() - 1)], m))?;
        self.check_instances(file, &w[0], &ops)?;
        let owner = self.next_run();
        let restart = Restart {
            file: inc.uid,
            entity: 0,
        };
        self.push_xf(ops, restart, owner);
        loop {
            let run = self.next_run();
            self.run(inc, 0, run)?;
            if self.xf.last().is_none_or(|f| f.owner != owner) {
                break;
            }
            if self.next_instance().is_none() {
                break;
            }
        }
        Ok(())
    }
}
