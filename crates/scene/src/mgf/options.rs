//! The reader's options and the statistics of a load.

/// Reader options.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// Segments per quarter circle for `sph`, `cyl`, `cone`, `ring`, `torus` (the parser
    /// library's `mg_nqcdivs`). Default 4, RenderPark's default.
    pub nqcdivs: usize,
    /// Which MGF axis is up. MGF (like Radiance) is Z-up and that is the default; some files
    /// are modelled Y-up (the shared `cornell.mgf` has its height along MGF y).
    pub up: UpAxis,
}

/// The MGF axis that points up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UpAxis {
    /// `(x, y, z) → (x, z, −y)`: MGF's (and Radiance's) convention.
    #[default]
    Z,
    /// Points are taken as they are (the file is already +Y up).
    Y,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            nqcdivs: 4,
            up: UpAxis::Z,
        }
    }
}

/// What a load read and produced.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Files read (the main file and every include, counted once per `i` entity).
    pub files: usize,
    /// Entities interpreted (array and include repetitions included).
    pub entities: usize,
    /// `f` (and `fh`) entities interpreted.
    pub faces: usize,
    /// `sph`, `cyl`, `cone`, `ring`, `torus` and `prism` entities interpreted.
    pub primitives: usize,
    /// Output polygons, triangles + quads: RenderPark's "input polygons" (its patch count,
    /// one-sided) for the same file. Equal to the scene's polygon count.
    pub polygons: usize,
    /// Output triangles.
    pub triangles: usize,
    /// Output quads.
    pub quads: usize,
    /// Faces dropped as degenerate (Newell normal below 1e-6, as RenderPark).
    pub degenerate_faces: usize,
    /// Faces whose ear clipping gave up part way (RenderPark's "mis-built polygonal face").
    pub misbuilt_faces: usize,
    /// Zero-area ears skipped while ear clipping (seams, collinear vertices).
    pub zero_area_ears: usize,
    /// Faces of more than 100 vertices, fan-split (RenderPark drops them, so
    /// [`Stats::polygons`] exceeds its count by their polygons).
    pub large_faces: usize,
    /// Emitting polygons (material with non-zero `ed`).
    pub emitter_polygons: usize,
}
