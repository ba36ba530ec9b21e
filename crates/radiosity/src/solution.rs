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

use crate::error::{Error, SolutionError};
use crate::input::{Input, Side, Source};
use crate::link::Node;
use crate::solver::Solver;
use crate::visibility::Visibility;

/// First bytes of a solution file.
pub const SOLUTION_MAGIC: [u8; 8] = *b"PROVISOL";

/// Version of the solution format; bumped whenever the stored state changes shape or
/// meaning (15: the linear coefficients are of the mean-free basis φ̃ᵢ = φᵢ − ⟨φᵢ⟩, so an
/// older file's would be read against other functions on tapered quads).
pub const SOLUTION_FORMAT_VERSION: u32 = 15;

const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8;

/// The stored state, field by field in the order of the format (postcard writes a struct
/// as its fields in order, with no names): what [`Solver`] keeps, less what is rebuilt on
/// load (the BVH and coverage, the quadrature rules, the gather's packed surfaces, the
/// row sums' cache, the link ends, the view importance). Its order is the format's, not
/// the solver's layout: a field added, removed or moved here is a new format version.
macro_rules! stored_fields {
    ($($(#[$doc:meta])* $field:ident: $ty:ty,)*) => {
        /// The stored state, borrowed from a solver (for writing).
        #[derive(serde::Serialize)]
        struct StoredRef<'a> {
            $($(#[$doc])* $field: &'a $ty,)*
        }

        /// The stored state, owned (for reading).
        #[derive(serde::Deserialize)]
        struct Stored {
            $($(#[$doc])* $field: $ty,)*
        }
    };
}

stored_fields! {
    settings: crate::Settings,
    lights: Vec<Source>,
    sides: Vec<Side>,
    side_info: Vec<crate::cluster::SideInfo>,
    side_of_input: Vec<[u32; 2]>,
    elements: crate::element::ElementSet,
    clusters: crate::cluster::ClusterTree,
    links: Vec<crate::link::Link>,
    link_lin: Vec<[f32; 8]>,
    light_links: Vec<crate::link::LightLink>,
    side_ranges: Vec<(u32, u32)>,
    cluster_links_end: u32,
    phi: f32,
    b_ref: f32,
    min_area: f32,
    rays: u64,
    iterations: usize,
    warnings: Vec<crate::Warning>,
    reports: Vec<crate::IterationReport>,
    link_limit_hit: bool,
    max_depth: u8,
    row_scale: Vec<f32>,
    /// Per element, then per cluster (postcard writes a struct as its fields in order).
    checked: crate::state::Checked,
    settled: bool,
    iterations_at_change: usize,
    gather_cache: crate::selective::GatherCache,
    fold_pending: bool,
    tail: Option<crate::state::LinkRanges>,
    links_unsorted: bool,
    h_gathered: bool,
    dead_links: usize,
    deferred_moves: Vec<crate::moved_boxes::MovedBoxes>,
    removed: Vec<bool>,
    reinsert_pending: Vec<u32>,
}

impl Solver {
    /// Encodes the stored state (postcard).
    fn encode_state(&self) -> Result<Vec<u8>, postcard::Error> {
        postcard::to_stdvec(&StoredRef {
            settings: &self.settings,
            lights: &self.lights,
            sides: &self.sides,
            side_info: &self.side_info,
            side_of_input: &self.side_of_input,
            elements: &self.elements,
            clusters: &self.clusters,
            links: &self.links,
            link_lin: &self.link_lin,
            light_links: &self.light_links,
            side_ranges: &self.order.side_ranges,
            cluster_links_end: &self.order.cluster_links_end,
            phi: &self.phi,
            b_ref: &self.b_ref,
            min_area: &self.min_area,
            rays: &self.rays,
            iterations: &self.iterations,
            warnings: &self.warnings,
            reports: &self.reports,
            link_limit_hit: &self.refine.link_limit_hit,
            max_depth: &self.max_depth,
            row_scale: &self.rows.scale,
            checked: &self.refine.checked,
            settled: &self.settled,
            iterations_at_change: &self.iterations_at_change,
            gather_cache: &self.gather.cache,
            fold_pending: &self.changes.fold_pending,
            tail: &self.order.tail,
            links_unsorted: &self.order.unsorted,
            h_gathered: &self.gather.h_gathered,
            dead_links: &self.order.dead,
            deferred_moves: &self.changes.deferred_moves,
            removed: &self.removed,
            reinsert_pending: &self.changes.reinsert_pending,
        })
    }

    /// A solver from a decoded state, with the visibility `visibility`; what is not stored
    /// starts empty (rebuilt on load or by the next iteration).
    fn from_stored(st: Stored, visibility: Visibility) -> Solver {
        use crate::state::{Changes, GatherState, LinkOrder, RefineState, RowGuard, Rules};
        Solver {
            rules: Rules::new(&st.settings),
            settings: st.settings,
            lights: st.lights,
            sides: st.sides,
            side_info: st.side_info,
            side_of_input: st.side_of_input,
            elements: st.elements,
            clusters: st.clusters,
            links: st.links,
            link_lin: st.link_lin,
            light_links: st.light_links,
            order: LinkOrder {
                side_ranges: st.side_ranges,
                cluster_links_end: st.cluster_links_end,
                tail: st.tail,
                unsorted: st.links_unsorted,
                dead: st.dead_links,
            },
            visibility,
            phi: st.phi,
            b_ref: st.b_ref,
            min_area: st.min_area,
            rays: st.rays,
            iterations: st.iterations,
            warnings: st.warnings,
            reports: st.reports,
            max_depth: st.max_depth,
            settled: st.settled,
            iterations_at_change: st.iterations_at_change,
            hidden: Vec::new(),
            removed: st.removed,
            refine: RefineState {
                checked: st.checked,
                link_limit_hit: st.link_limit_hit,
            },
            rows: RowGuard {
                scale: st.row_scale,
                ..RowGuard::default()
            },
            gather: GatherState {
                cache: st.gather_cache,
                h_gathered: st.h_gathered,
                ..GatherState::default()
            },
            changes: Changes {
                fold_pending: st.fold_pending,
                deferred_moves: st.deferred_moves,
                reinsert_pending: st.reinsert_pending,
                ends: Vec::new(),
            },
            view: Default::default(),
        }
    }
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
/// every light's position, flux, cone and measured distribution, bit for bit.
fn input_hash(sides: &[Side], lights: &[Source]) -> u64 {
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
        let l = match l {
            Source::Point(l) => l,
            Source::Distant(d) => {
                h.u32(2);
                h.f32s(&d.direction.to_array());
                h.f32s(&d.illuminance);
                if let Some(p) = &d.sky {
                    h.u32(p.len as u32);
                    for c in &p.corners {
                        h.f32s(&c.to_array());
                    }
                    h.f32s(&p.luminance);
                }
                continue;
            }
        };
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
        match &l.measured {
            None => h.u32(0),
            Some(m) => {
                h.u32(1);
                h.f32s(&m.world_to_local.to_array());
                h.u32(m.body.0);
                h.u32(m.body.1);
                let d = &m.distribution;
                h.u32(d.system as u32);
                h.u32(d.symmetry as u32);
                for v in [&d.planes, &d.angles, &d.candela] {
                    h.u32(v.len() as u32);
                    for x in v.iter() {
                        h.bytes(&x.to_le_bytes());
                    }
                }
                h.bytes(&m.distribution_flux.to_le_bytes());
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
        let state = self
            .encode_state()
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
        let (found, expected) = (u64_at(12), input_hash(&v.sides, &Source::of(input)));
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
        let stored: Stored = postcard::from_bytes(&state)
            .map_err(|e| SolutionError::Corrupt(format!("cannot decode the state: {e}")))?;
        let two_sided: Vec<bool> = input.patches.iter().map(|p| p.two_sided).collect();
        let mut s = Solver::from_stored(stored, Visibility::new(&v.prims, &two_sided));
        s.settings
            .check()
            .map_err(|e| SolutionError::Corrupt(format!("stored settings: {e}")))?;
        s.check_consistency(input, &v.sides)
            .map_err(SolutionError::Corrupt)?;
        s.hidden = s.find_hidden_sides();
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
            .changes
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
        if self.lights.len() != input.point_lights.len() + input.distant_lights.len() {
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
        if self.order.side_ranges.len() != n_sides
            || self.order.cluster_links_end > n_links
            || self
                .order
                .side_ranges
                .iter()
                .any(|&(a, b)| a > b || b > n_links)
            || self.order.tail.as_ref().is_some_and(|t| {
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
