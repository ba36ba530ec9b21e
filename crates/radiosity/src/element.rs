//! Elements: the nodes of each patch's quadtree, in one flat arena.

use crate::geometry::Polygon;

/// Index of an [`Element`] in its [`ElementSet`].
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct ElementId(pub u32);

/// "No element".
pub(crate) const NONE: u32 = u32::MAX;

/// A per-element array after the arena's compaction ([`crate::Solver::compact`]): entry
/// `i` is the old entry of element `old_ids[i]`, `missing` for an element the array did
/// not cover (created since it was last filled).
pub(crate) fn follow_compaction<T: Copy>(v: &[T], old_ids: &[u32], missing: T) -> Vec<T> {
    old_ids
        .iter()
        .map(|&o| v.get(o as usize).copied().unwrap_or(missing))
        .collect()
}

/// A quadtree node of one side of an input polygon [HSA91].
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Element {
    /// Its geometry (a quarter of its parent's, by midpoint split).
    pub polygon: Polygon,
    /// The side (patch) it belongs to.
    pub side: u32,
    /// Parent element, or `u32::MAX` for a root.
    pub parent: u32,
    /// First of the four contiguous children, or `u32::MAX` for a leaf.
    pub first_child: u32,
    /// Depth in the quadtree (root 0).
    pub depth: u8,
    /// Radiosity B (lm/m²) per channel: exitance at leaves, area average above.
    pub b: [f32; 3],
    /// Irradiance gathered at this level during the current iteration (lm/m²), before ρ.
    pub h: [f32; 3],
    /// Linear-basis coefficients `b₁, b₂` of the radiosity (per channel; zero with the
    /// constant basis), [`crate::basis`]. `b` is `b₀`.
    pub b_lin: [[f32; 3]; 2],
    /// Linear-basis coefficients of the gathered irradiance.
    pub h_lin: [[f32; 3]; 2],
}

impl Element {
    /// True for a leaf.
    pub fn is_leaf(&self) -> bool {
        self.first_child == NONE
    }

    /// All radiosity coefficients `[b₀, b₁, b₂]`.
    pub fn coefficients(&self) -> [[f32; 3]; 3] {
        [self.b, self.b_lin[0], self.b_lin[1]]
    }

    /// Radiosity at the element's own parameters `(s, t)` (its mean with the constant
    /// basis).
    pub fn radiosity_at(&self, s: f32, t: f32) -> [f32; 3] {
        let m = crate::basis::mean_offsets(&self.polygon);
        let phi = crate::basis::element_basis(self.polygon.is_triangle(), m, s, t);
        let mut b = self.b;
        for j in 0..2 {
            for c in 0..3 {
                b[c] += phi[j + 1] * self.b_lin[j][c];
            }
        }
        b
    }

    /// Child ids (empty for a leaf).
    pub fn children(&self) -> std::ops::Range<u32> {
        if self.is_leaf() {
            0..0
        } else {
            self.first_child..self.first_child + 4
        }
    }
}

/// The arena of all elements.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ElementSet {
    /// Elements; roots first, one per side in side order.
    pub elements: Vec<Element>,
}

impl ElementSet {
    /// Adds a root element.
    pub fn push_root(&mut self, polygon: Polygon, side: u32, b: [f32; 3]) -> ElementId {
        self.elements.push(Element {
            polygon,
            side,
            parent: NONE,
            first_child: NONE,
            depth: 0,
            b,
            h: [0.0; 3],
            b_lin: [[0.0; 3]; 2],
            h_lin: [[0.0; 3]; 2],
        });
        ElementId(self.elements.len() as u32 - 1)
    }

    /// Splits a leaf into its four midpoint children (lazy: a no-op if already split);
    /// children start with the parent's radiosity function (pushed exactly,
    /// [`crate::basis`]). Returns the first child.
    pub fn subdivide(&mut self, id: ElementId) -> u32 {
        let e = self.elements[id.0 as usize];
        if !e.is_leaf() {
            return e.first_child;
        }
        let first = self.elements.len() as u32;
        let p = crate::basis::push_matrices(e.polygon.is_triangle());
        let coeffs = e.coefficients();
        let mp = crate::basis::mean_offsets(&e.polygon);
        for (k, polygon) in e.polygon.split().into_iter().enumerate() {
            let mc = crate::basis::mean_offsets(&polygon);
            let b = crate::basis::push_element(&p[k], mp, mc, &coeffs);
            self.elements.push(Element {
                polygon,
                side: e.side,
                parent: id.0,
                first_child: NONE,
                depth: e.depth.saturating_add(1),
                b: b[0],
                h: [0.0; 3],
                b_lin: [b[1], b[2]],
                h_lin: [[0.0; 3]; 2],
            });
        }
        self.elements[id.0 as usize].first_child = first;
        first
    }

    /// The element by id.
    pub fn get(&self, id: ElementId) -> &Element {
        &self.elements[id.0 as usize]
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }
}
