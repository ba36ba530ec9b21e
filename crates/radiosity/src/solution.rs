//! Solution files (DESIGN R7: "at start it computes the initial solution or loads it from a
//! file"): the complete state of a [`Solver`] — settings, element quadtrees, clusters,
//! links, light links, radiosities, iteration count, reports and warnings — so that a
//! later run resumes without recomputing anything. The visibility structures (BVH,
//! coverage of coincident surfaces) and the quadrature rules are not stored: they are
//! rebuilt from the [`Input`] and the settings on load.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 8 | [`SOLUTION_MAGIC`] `b"PROVISOL"` |
//! | 4 | format version, [`SOLUTION_FORMAT_VERSION`] |
//! | 8 | FNV-1a 64 hash of the input (geometry, ρ, E, object ids, lights) |
//! | 8 | payload length in bytes |
//! | 8 | FNV-1a 64 checksum of the payload |
//! | n | payload: the solver state in `postcard` (serde, varint integers, raw `f32`), deflated (zlib, fast level) |
//!
//! Floats are stored bit for bit, so a loaded solution gives the same radiosities and
//! illuminances, and its next [`Solver::iterate`] the same result, as the saved solver.
//! The engine does no file I/O: these functions take `impl Write` / `impl Read`.

use std::io::{Read, Write};

use crate::error::Error;
use crate::input::{Input, PointLight, Side};
use crate::link::Node;
use crate::quadrature::GaussLegendre;
use crate::solver::Solver;
use crate::visibility::Visibility;

/// First bytes of a solution file.
pub const SOLUTION_MAGIC: [u8; 8] = *b"PROVISOL";

/// Version of the solution format; bumped whenever the stored state changes shape.
pub const SOLUTION_FORMAT_VERSION: u32 = 13;

const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8;

/// Why a solution file was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SolutionError {
    /// Reading or writing failed.
    #[error("I/O error ({kind:?}): {message}")]
    Io {
        /// The I/O error kind.
        kind: std::io::ErrorKind,
        /// Its message.
        message: String,
    },
    /// The data does not start with [`SOLUTION_MAGIC`].
    #[error("not a Provis solution file (bad magic number)")]
    NotASolution,
    /// Written by another version of the format.
    #[error("format version {found}, this build reads version {expected}")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads and writes.
        expected: u32,
    },
    /// The solution belongs to another scene (or the scene changed since).
    #[error(
        "it was computed for another scene (input hash {found:016x}, this scene {expected:016x})"
    )]
    ForeignInput {
        /// Hash in the file.
        found: u64,
        /// Hash of the given input.
        expected: u64,
    },
    /// The file ends early.
    #[error("truncated: {0}")]
    Truncated(&'static str),
    /// The payload is damaged or inconsistent.
    #[error("corrupt: {0}")]
    Corrupt(String),
}

impl From<std::io::Error> for SolutionError {
    fn from(e: std::io::Error) -> SolutionError {
        SolutionError::Io {
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

impl From<SolutionError> for Error {
    fn from(e: SolutionError) -> Error {
        Error::Solution(e)
    }
}

/// Placeholder for the skipped BVH field while deserialising (replaced on load).
pub(crate) fn unbuilt_visibility() -> Visibility {
    Visibility::new(&[], &[])
}

/// Placeholder for the skipped quadrature rules while deserialising (replaced on load).
pub(crate) fn unbuilt_rule() -> GaussLegendre {
    GaussLegendre::new(1)
}

/// FNV-1a, 64 bits (Fowler–Noll–Vo): a stable, dependency-free hash (not cryptographic).
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Fnv1a {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.u32(x.to_bits());
        }
    }
}

/// The hash of an input stored in solution files, over what the engine keeps of it after
/// validation: every side's polygon (used vertices), input patch, object, ρ and E, and
/// every light's position, flux and cone, bit for bit.
fn input_hash(sides: &[Side], lights: &[PointLight]) -> u64 {
    let mut h = Fnv1a::new();
    h.u32(sides.len() as u32);
    for s in sides {
        h.u32(s.polygon.len as u32);
        for v in s.polygon.verts() {
            h.f32s(&v.to_array());
        }
        h.u32(s.input);
        h.u32(s.object);
        h.f32s(&s.rho);
        h.f32s(&s.e);
    }
    h.u32(lights.len() as u32);
    for l in lights {
        h.f32s(&l.position.to_array());
        h.f32s(&l.flux);
        match &l.spot {
            None => h.u32(0),
            Some(s) => {
                h.u32(1);
                h.f32s(&s.direction.to_array());
                h.f32s(&[s.beam_width, s.cut_off_angle]);
            }
        }
    }
    h.0
}

fn checksum(b: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(b);
    h.0
}

impl Solver {
    /// Writes the complete state of this solver (see the module documentation for the
    /// layout). A hash of the input it was built from goes into the header so that
    /// [`Solver::read_solution`] refuses the file for another scene.
    pub fn write_solution(&self, w: &mut impl Write) -> Result<(), Error> {
        let state = postcard::to_stdvec(self)
            .map_err(|e| SolutionError::Corrupt(format!("cannot encode the state: {e}")))?;
        // Deflate: links of the constant basis carry zero linear coefficients, and ids
        // repeat; this shrinks office.wrl's solution about threefold.
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        z.write_all(&state).map_err(SolutionError::from)?;
        let payload = z.finish().map_err(SolutionError::from)?;
        let mut header = Vec::with_capacity(HEADER_LEN);
        header.extend_from_slice(&SOLUTION_MAGIC);
        header.extend_from_slice(&SOLUTION_FORMAT_VERSION.to_le_bytes());
        header.extend_from_slice(
            &input_hash(&self.sides_in_input_order(), &self.lights).to_le_bytes(),
        );
        header.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        header.extend_from_slice(&checksum(&payload).to_le_bytes());
        w.write_all(&header).map_err(SolutionError::from)?;
        w.write_all(&payload).map_err(SolutionError::from)?;
        w.flush().map_err(SolutionError::from)?;
        Ok(())
    }

    /// Reads a solution written by [`Solver::write_solution`] for the same `input`:
    /// the state is restored as saved and the BVH is rebuilt from `input`. Refuses
    /// (with [`Error::Solution`]) other files, other format versions, solutions of
    /// another input, and truncated, corrupted or inconsistent data; never panics.
    pub fn read_solution(input: &Input, r: &mut impl Read) -> Result<Solver, Error> {
        let mut header = [0u8; HEADER_LEN];
        read_exact(r, &mut header, "header")?;
        let u64_at = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&header[i..i + 8]);
            u64::from_le_bytes(b)
        };
        if header[..8] != SOLUTION_MAGIC {
            return Err(SolutionError::NotASolution.into());
        }
        let mut vb = [0u8; 4];
        vb.copy_from_slice(&header[8..12]);
        let version = u32::from_le_bytes(vb);
        if version != SOLUTION_FORMAT_VERSION {
            return Err(SolutionError::Version {
                found: version,
                expected: SOLUTION_FORMAT_VERSION,
            }
            .into());
        }
        let v = input.validate()?;
        let (found, expected) = (u64_at(12), input_hash(&v.sides, &input.point_lights));
        if found != expected {
            return Err(SolutionError::ForeignInput { found, expected }.into());
        }
        let len = u64_at(20);
        let sum = u64_at(28);
        // Read at most `len` bytes without trusting `len` for an allocation.
        let mut payload = Vec::new();
        r.take(len)
            .read_to_end(&mut payload)
            .map_err(SolutionError::from)?;
        if (payload.len() as u64) < len {
            return Err(SolutionError::Truncated("payload").into());
        }
        if checksum(&payload) != sum {
            return Err(SolutionError::Corrupt("payload checksum mismatch".into()).into());
        }
        // Inflate at most 256 × the payload (real states deflate about 3×), so a crafted
        // file cannot claim unbounded memory.
        let limit = 256 * payload.len() as u64 + (1 << 20);
        let mut state = Vec::new();
        flate2::read::ZlibDecoder::new(payload.as_slice())
            .take(limit + 1)
            .read_to_end(&mut state)
            .map_err(|e| SolutionError::Corrupt(format!("cannot inflate the state: {e}")))?;
        if state.len() as u64 > limit {
            return Err(
                SolutionError::Corrupt("the state inflates beyond its bound".into()).into(),
            );
        }
        let mut s: Solver = postcard::from_bytes(&state)
            .map_err(|e| SolutionError::Corrupt(format!("cannot decode the state: {e}")))?;
        s.settings
            .check()
            .map_err(|e| SolutionError::Corrupt(format!("stored settings: {e}")))?;
        s.check_consistency(input, &v.sides)
            .map_err(SolutionError::Corrupt)?;
        let two_sided: Vec<bool> = input.patches.iter().map(|p| p.two_sided).collect();
        s.visibility = Visibility::new(&v.prims, &two_sided);
        s.hidden = s.find_hidden_sides();
        s.rule_r = GaussLegendre::new(s.settings.receiver_order);
        s.rule_s = GaussLegendre::new(s.settings.visibility_order);
        s.rule_near = GaussLegendre::new(s.settings.near_order);
        Ok(s)
    }

    /// Every stored index within range and the sides those of `input`, so that a
    /// decoded state cannot make later queries or iterations index out of bounds.
    fn check_consistency(&self, input: &Input, sides: &[crate::input::Side]) -> Result<(), String> {
        let n_sides = self.sides.len();
        let live = n_sides - self.removed_count();
        if live != sides.len()
            || self.side_info.len() != n_sides
            || !(self.removed.is_empty() || self.removed.len() == n_sides)
            || self.side_of_input.len() != input.patches.len()
        {
            return Err(format!(
                "{} sides stored, the input has {}",
                live,
                sides.len()
            ));
        }
        if self
            .side_of_input
            .iter()
            .flatten()
            .any(|&s| s != u32::MAX && s as usize >= n_sides)
        {
            return Err("side out of range".into());
        }
        let n_clusters = self.clusters.clusters.len();
        if self
            .reinsert_pending
            .iter()
            .any(|&c| c as usize >= n_clusters)
        {
            return Err("cluster to re-insert out of range".into());
        }
        // The live sides, by input patch (objects added and removed by updates leave
        // them out of patch order).
        let stored = self.sides_in_input_order();
        if stored.len() != sides.len()
            || stored
                .iter()
                .zip(sides)
                .any(|(a, b)| a.polygon != b.polygon || a.input != b.input)
        {
            return Err("stored sides differ from the input's".into());
        }
        if self.lights.len() != input.point_lights.len() {
            return Err("light count differs from the input's".into());
        }
        for p in 0..input.patches.len() {
            for back in [false, true] {
                if self.side(p, back).is_some_and(|e| e.0 as usize >= n_sides) {
                    return Err(format!("patch {p}: side out of range"));
                }
            }
        }
        if self.side(input.patches.len(), false).is_some() {
            return Err("more patches stored than the input has".into());
        }
        let els = &self.elements.elements;
        let n_el = els.len();
        if n_el < n_sides {
            return Err("fewer elements than sides".into());
        }
        for (i, e) in els.iter().enumerate() {
            let child_ok = e.is_leaf() || (e.first_child as usize).saturating_add(4) <= n_el;
            let parent_ok = e.parent == u32::MAX || (e.parent as usize) < n_el;
            if e.side as usize >= n_sides || !child_ok || !parent_ok {
                return Err(format!("element {i}: index out of range"));
            }
            if (e.first_child as usize) <= i && !e.is_leaf() {
                return Err(format!("element {i}: children before their parent"));
            }
        }
        if self
            .side_info
            .iter()
            .any(|s| s.root.0 as usize >= n_el || s.object == u32::MAX)
        {
            return Err("side root out of range".into());
        }
        let c = &self.clusters;
        let n_cl = c.clusters.len();
        let node_ok = |n: &Node| match n {
            Node::Element(e) => (e.0 as usize) < n_el,
            Node::Cluster(k) => (k.0 as usize) < n_cl,
        };
        for cl in &c.clusters {
            let (a, b) = cl.children;
            let (sa, sb) = cl.sides;
            if a > b || b as usize > c.children.len() || sa > sb || sb as usize > c.side_order.len()
            {
                return Err("cluster range out of bounds".into());
            }
        }
        if !c.children.iter().all(node_ok)
            || c.side_order.iter().any(|&s| s as usize >= n_sides)
            || c.root.as_ref().is_some_and(|r| !node_ok(r))
        {
            return Err("cluster tree index out of range".into());
        }
        if !self
            .links
            .iter()
            .all(|l| node_ok(&l.receiver) && node_ok(&l.source))
        {
            return Err("link end out of range".into());
        }
        if self
            .links
            .iter()
            .any(|l| l.lin != crate::link::NO_LIN && l.lin as usize >= self.link_lin.len())
        {
            return Err("link coefficients out of range".into());
        }
        if self
            .light_links
            .iter()
            .any(|l| l.light as usize >= self.lights.len() || l.receiver.0 as usize >= n_el)
        {
            return Err("light link out of range".into());
        }
        let n_links = self.links.len() as u32;
        if self.side_ranges.len() != n_sides
            || self.cluster_links_end > n_links
            || self.side_ranges.iter().any(|&(a, b)| a > b || b > n_links)
            || self.tail.as_ref().is_some_and(|t| {
                t.clusters.0 > t.clusters.1
                    || t.clusters.1 > n_links
                    || t.sides.len() != n_sides
                    || t.sides.iter().any(|&(a, b)| a > b || b > n_links)
            })
        {
            return Err("link ranges out of bounds".into());
        }
        Ok(())
    }
}

fn read_exact(r: &mut impl Read, buf: &mut [u8], what: &'static str) -> Result<(), Error> {
    r.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            SolutionError::Truncated(what)
        } else {
            SolutionError::from(e)
        }
    })?;
    Ok(())
}
