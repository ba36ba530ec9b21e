//! What the parser hands the builder: an MGF file as a plain, ordered description, every
//! context already resolved (names looked up, transforms applied, arrays and includes
//! expanded, primitives tessellated), in the order the entities came.
//!
//! The parser plays the part of the MGF parser library (contexts, transforms, includes,
//! primitives turned into faces); the builder plays the part of RenderPark's reader (faces
//! split into triangles and quads, materials converted, shape objects made). Items arrive one
//! by one through a [`Sink`], so a file never has to be held twice in memory.

use std::fmt;
use std::path::Path;
use std::rc::Rc;

use super::color::Color;
use super::faces::FaceVertex;

/// A position in an MGF file, cheap to copy around with every face.
#[derive(Clone, Debug)]
pub(crate) struct At {
    /// The file.
    pub path: Rc<Path>,
    /// 1-based line.
    pub line: u32,
    /// 1-based column (characters).
    pub column: u32,
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.path.display(), self.line, self.column)
    }
}

/// An MGF material context (`m`, `sides`, `rd`, `td`, `ed`, `rs`, `ts`, `ir`) as given: the
/// coefficients with the colour current when each was set.
#[derive(Clone, Debug)]
pub(crate) struct MgfMaterial {
    /// 1 or 2.
    pub sides: u8,
    /// Diffuse reflectance and its colour.
    pub rd: f64,
    pub rd_c: Color,
    /// Diffuse transmittance and its colour.
    pub td: f64,
    pub td_c: Color,
    /// Diffuse emittance (lm/m²) and its colour.
    pub ed: f64,
    pub ed_c: Color,
    /// Specular reflectance, its roughness and colour.
    pub rs: f64,
    pub rs_a: f64,
    pub rs_c: Color,
    /// Specular transmittance, its roughness and colour.
    pub ts: f64,
    pub ts_a: f64,
    pub ts_c: Color,
    /// Version: new on every change (the builder makes one scene material per version).
    pub version: u64,
}

impl MgfMaterial {
    /// The unnamed material: "a perfect two-sided black absorber" (`m` page).
    pub fn new(version: u64) -> MgfMaterial {
        MgfMaterial {
            sides: 2,
            rd: 0.0,
            rd_c: Color::default(),
            td: 0.0,
            td_c: Color::default(),
            ed: 0.0,
            ed_c: Color::default(),
            rs: 0.0,
            rs_a: 0.0,
            rs_c: Color::default(),
            ts: 0.0,
            ts_a: 0.0,
            ts_c: Color::default(),
            version,
        }
    }
}

/// One face, in the MGF frame with the transforms applied.
pub(crate) struct Face {
    /// The `f`, `fh` or primitive entity that made it.
    pub at: At,
    /// Its vertices, in the file's order.
    pub vertices: Vec<FaceVertex>,
    /// Made by a curved primitive (its quads are kept whole whatever their shape).
    pub from_primitive: bool,
    /// The transform mirrors: the vertex order is reversed to keep the orientation.
    pub reversed: bool,
    /// The material current at the face.
    pub material: MgfMaterial,
    /// Its name, `None` for the unnamed material.
    pub material_name: Option<Rc<str>>,
}

/// One step of the description.
pub(crate) enum Item {
    /// An object opens under the innermost open one (`o name`, or an array instance).
    Open {
        /// The object's wanted name (made unique by the builder).
        name: String,
        /// What made it, for the object's source label.
        source: &'static str,
        /// Where it was defined (`o` entities only).
        at: Option<String>,
    },
    /// `o` without a name: the innermost object closes (a warning when none is open).
    Close {
        /// The `o` entity.
        at: String,
    },
    /// A transform ended: only the first `depth` objects stay open.
    CloseTo {
        /// Objects left open.
        depth: usize,
    },
    /// A face.
    Face(Face),
    /// A warning, kept as it is.
    Warn {
        /// Warning code.
        code: &'static str,
        /// One sentence.
        message: String,
        /// `file:line:col` or a file, when known.
        location: Option<String>,
    },
    /// A warning counted per code: the first message and location are kept.
    Counted {
        /// Warning code.
        code: &'static str,
        /// One sentence.
        message: String,
        /// `file:line:col`.
        location: String,
    },
}

/// Where the parser's items go.
pub(crate) trait Sink {
    /// Takes the next item.
    fn item(&mut self, item: Item);
    /// Polygons made so far: the parser stops runaway input by the size of its output.
    fn polygons(&self) -> usize;
}
