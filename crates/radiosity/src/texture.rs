//! Radiosity textures (the paper's §3.2.4): an image pyramid per side of every input
//! polygon, and per-object atlases of the finest level.
//!
//! With the linear basis a cell takes the mean of its element's linear function over
//! it (its value at the cell's centroid).
//!
//! With [`TextureSettings::smooth`] (the default, for display) a cell takes instead the
//! smooth reconstruction of the level's elements at its centre ([`crate::smooth`]:
//! corners averaged between neighbours that agree, interpolated inside each element,
//! sharp jumps kept), so the image shows no blocks; without it, the exact means below.
//!
//! Each side gets an image whose size follows its extent (`texels_per_metre`, rounded to
//! a power of two per direction, at most `max_size`) and its elements (more texels where
//! they are finer, up to `detail_texels_per_metre`). Level `k` of its pyramid samples
//! the element quadtree at depth `k`: a texel is the area-weighted mean of the depth-`k`
//! cells it covers, a cell being the depth-`k` element there or, below a leaf, the
//! leaf's part of it. This is exactly the paper's construction — *push* (a level
//! inherits its parent level's value where the hierarchy stops, plus what links deposited
//! at that level: the element radiosity `B` already holds both after the solver's
//! push–pull) and *pull* (a texel over finer elements is the mean of its children) — so
//! every level is a valid image of the solution: the area-weighted mean of every level is
//! the side's radiosity.
//!
//! Parameter space: quads are sampled over their bilinear parameters `(s, t)` ∈ [0,1]²,
//! texel column along `s`, row along `t` ([`crate::geometry::Polygon::point`]); triangles
//! over their barycentric `(b₁, b₂)` in the lower-left half of a square image (`s + t ≤
//! 1`), the other half filled by mirroring across the diagonal so that filtering never
//! blends in black.
//!
//! Values are linear radiosity `B` in lm/m² per channel (luminance `B/π` cd/m²); encoding
//! for display (exposure, sRGB) is the caller's business.

use crate::element::Element;
use crate::smooth::SmoothField;
use crate::solver::Solver;

/// Resolution of radiosity textures.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TextureSettings {
    /// Texels per metre along each parameter direction before rounding to a power of two.
    pub texels_per_metre: f32,
    /// Largest image side, texels (a power of two is best).
    pub max_size: u32,
    /// The most texels per metre a side gets where its elements are finer than
    /// `texels_per_metre` ([`Solver`]'s refinement following the light's gradient).
    #[serde(default = "detail_default")]
    pub detail_texels_per_metre: f32,
    /// Texels from the smooth reconstruction of the elements ([`crate::smooth`]) rather
    /// than from their exact means (constant blocks, or the linear basis's discontinuous
    /// ramps).
    #[serde(default = "yes")]
    pub smooth: bool,
    /// The final gather at texels ([`crate::texel_gather`]): the light computed at every
    /// texel rather than read from the elements. Costs a point query per texel; off by
    /// default.
    #[serde(default)]
    pub gather: TexelGather,
}

/// How much of a texel's light the final gather at texels computes at the texel
/// ([`crate::texel_gather`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TexelGather {
    /// None: the texels are the elements' radiosity (smooth or blocks).
    #[default]
    Off,
    /// The direct light, exact at the texel; the reflected light the smooth
    /// reconstruction of what the elements received.
    Direct,
    /// The direct light and the reflected light, both gathered at the texel (the
    /// reflected light from the elements' radiosity, [`Solver::reflected_illuminance`]):
    /// what `provis render --shading gather` computes at a pixel, at every texel.
    Full,
}

/// What the final gather at texels needs from the whole solution, computed once per
/// call of [`Solver::atlases`] or [`Solver::radiosity_pyramid`].
pub(crate) struct GatherInput {
    /// [`Solver::penumbra_marks`].
    marks: Vec<bool>,
    /// [`Solver::indirect_irradiance`] with [`TexelGather::Direct`]; `None` with
    /// [`TexelGather::Full`] (the reflected light is gathered at each texel).
    indirect: Option<Vec<[f32; 3]>>,
}

fn yes() -> bool {
    true
}

fn detail_default() -> f32 {
    TextureSettings::default().detail_texels_per_metre
}

impl Default for TextureSettings {
    fn default() -> TextureSettings {
        TextureSettings {
            texels_per_metre: 16.0,
            max_size: 256,
            detail_texels_per_metre: 32.0,
            smooth: true,
            gather: TexelGather::Off,
        }
    }
}

/// A linear HDR RGB image, row-major, row 0 first; radiosity `B` in lm/m².
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Image {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// `width × height` texels, row after row.
    pub texels: Vec<[f32; 3]>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            texels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// The texel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.texels[(y * self.width + x) as usize]
    }

    fn set(&mut self, x: u32, y: u32, v: [f32; 3]) {
        self.texels[(y * self.width + x) as usize] = v;
    }

    /// Copies `src` with its top-left corner at `(x, y)`.
    fn blit(&mut self, src: &Image, x: u32, y: u32) {
        for row in 0..src.height {
            let d = ((y + row) * self.width + x) as usize;
            let s = (row * src.width) as usize;
            self.texels[d..d + src.width as usize]
                .copy_from_slice(&src.texels[s..s + src.width as usize]);
        }
    }
}

/// Where one side of an input polygon sits in its object's [`Atlas`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tile {
    /// Input polygon index.
    pub patch: u32,
    /// The back face of a two-sided polygon.
    pub back: bool,
    /// Column of the tile's first texel (inside its 1-texel gutter).
    pub x: u32,
    /// Row of the tile's first texel (inside its gutter).
    pub y: u32,
    /// Tile width, texels (gutter excluded).
    pub width: u32,
    /// Tile height, texels (gutter excluded).
    pub height: u32,
    /// Texture coordinates of the *input* polygon's vertices (first 3 or 4), glTF
    /// convention: `(0, 0)` is the top-left corner of texel (0, 0), `u` grows along
    /// columns, `v` along rows. For VRML97 use `t = 1 − v`. A back face is drawn with the
    /// input vertices in reverse order, each keeping its coordinates.
    pub uv: [[f32; 2]; 4],
}

/// The radiosity of every side of one object's polygons, packed in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// `InputPatch::object`.
    pub object: u32,
    /// The packed finest levels, with 1-texel gutters replicating each tile's border.
    pub image: Image,
    /// Tiles in patch order, front side before back side.
    pub tiles: Vec<Tile>,
}

/// `2^round(log2 x)`, clamped to `[1, max]`.
fn pow2_near(x: f32, max: u32) -> u32 {
    let max = max.max(1);
    if !(x.is_finite() && x > 1.0) {
        return 1;
    }
    let e = x.log2().round().clamp(0.0, 31.0) as u32;
    (1u32 << e.min(31)).min(max)
}

/// The radiosity at `(s, t)` of the deepest element at most `depth` levels below `id`
/// that contains it: its mean (constant basis) or its linear function there — the mean
/// over any sub-cell whose centroid is `(s, t)`, the parametrisation of a cell being
/// affine in its element's.
fn radiosity_at_depth(
    elements: &[Element],
    mut id: u32,
    mut s: f32,
    mut t: f32,
    depth: u32,
) -> [f32; 3] {
    for _ in 0..depth {
        let e = &elements[id as usize];
        if e.is_leaf() {
            break;
        }
        let (k, s2, t2) = e.polygon.child_of(s, t);
        id = e.first_child + k as u32;
        s = s2;
        t = t2;
    }
    elements[id as usize].radiosity_at(s, t)
}

impl Solver {
    /// The smooth reconstruction of the radiosity (lm/m² per channel) at parameters
    /// `(s, t)` of a side of an input polygon ([`crate::smooth`]; what the textures show
    /// with [`TextureSettings::smooth`]). `None` for an unknown side. Each call builds the
    /// corner values it needs afresh: for many points of one side, textures are cheaper.
    pub fn smooth_radiosity_at(
        &self,
        patch: usize,
        back: bool,
        s: f32,
        t: f32,
    ) -> Option<[f32; 3]> {
        let side = self.side(patch, back)?.0 as usize;
        let root = self.side_info[side].root.0;
        let mut field = SmoothField::new(&self.elements.elements, root, u32::MAX);
        Some(field.at(s, t))
    }

    /// Finest image size of a side: `texels_per_metre` along each parameter direction, or
    /// more where the side's elements are finer — as many texels as its deepest leaf has
    /// cells across (`2^depth`), up to `detail_texels_per_metre` — rounded to powers of
    /// two, at most `max_size`. The solver refines where the light varies (its oracle
    /// bounds each link's error), so the density follows the gradient: a wall lit evenly
    /// keeps the base density, the patch under a lamp or along a shadow gets its detail.
    /// With the final gather (`marks`, [`crate::texel_gather`]), a side a shadow edge
    /// crosses gets `detail_texels_per_metre` all over: the gather draws the edge, not
    /// the elements.
    fn texture_size(
        &self,
        side: usize,
        ts: &TextureSettings,
        marks: Option<&[bool]>,
    ) -> (u32, u32) {
        let root = self.side_info[side].root.0;
        let p = &self.elements.elements[root as usize].polygon;
        let shadowed = marks.is_some_and(|m| m.get(root as usize).copied().unwrap_or(false));
        let cells = if shadowed {
            f32::INFINITY
        } else {
            (1u64 << self.deepest_leaf(root).min(31)) as f32
        };
        let v = &p.vertices;
        let detail = ts.detail_texels_per_metre.max(ts.texels_per_metre);
        let density = |extent: f32| {
            let base = extent * ts.texels_per_metre;
            pow2_near(base.max(cells.min(extent * detail)), ts.max_size)
        };
        if p.is_triangle() {
            let n = density((2.0 * p.area).sqrt());
            (n, n)
        } else {
            let ls = 0.5 * ((v[1] - v[0]).length() + (v[2] - v[3]).length());
            let lt = 0.5 * ((v[3] - v[0]).length() + (v[2] - v[1]).length());
            (density(ls), density(lt))
        }
    }

    /// Depth of the deepest leaf below element `root`, relative to it.
    fn deepest_leaf(&self, root: u32) -> u32 {
        let el = &self.elements.elements;
        let base = el[root as usize].depth as u32;
        let mut deepest = base;
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            let e = &el[id as usize];
            if e.is_leaf() {
                deepest = deepest.max(e.depth as u32);
            } else {
                stack.extend(e.children());
            }
        }
        deepest - base
    }

    /// Level `w × h` (powers of two) of a side's pyramid.
    fn texture_level(
        &self,
        side: usize,
        w: u32,
        h: u32,
        smooth: bool,
        gather: Option<&GatherInput>,
    ) -> Image {
        let root = self.side_info[side].root.0;
        let el = &self.elements.elements;
        let poly = el[root as usize].polygon;
        let depth = w.max(h).trailing_zeros();
        let n = 1u32 << depth; // depth-k cells per parameter direction
        let mut img = Image::new(w, h);
        let mut field = smooth.then(|| SmoothField::new(el, root, depth));
        let mut value = |s: f32, t: f32| match field.as_mut() {
            Some(f) => f.at(s, t),
            None => radiosity_at_depth(el, root, s, t, depth),
        };
        if poly.is_triangle() {
            // Depth-k sub-triangles: square cell (i, j) holds the corner triangle (centroid
            // at (i+⅓, j+⅓)/n) and, off the diagonal, the inverted one ((i+⅔, j+⅔)/n).
            let nf = n as f32;
            for y in 0..h {
                for x in 0..w {
                    let (i, j) = (x, y);
                    let (i, j) = if i + j > n - 1 {
                        (n - 1 - j, n - 1 - i) // mirror across the diagonal
                    } else {
                        (i, j)
                    };
                    let mut c = |a: f32, b: f32| {
                        let (s, t) = ((i as f32 + a) / nf, (j as f32 + b) / nf);
                        value(s, t)
                    };
                    let lower = c(1.0 / 3.0, 1.0 / 3.0);
                    let v = if i + j + 1 < n {
                        let upper = c(2.0 / 3.0, 2.0 / 3.0);
                        [0, 1, 2].map(|k| 0.5 * (lower[k] + upper[k]))
                    } else {
                        lower
                    };
                    img.set(x, y, v);
                }
            }
        } else {
            // Quads: a texel covers (n/w) × (n/h) depth-k cells; weight each by the
            // bilinear Jacobian at its centre (exact cell area, the Jacobian of a planar
            // bilinear patch being bilinear in s and t).
            let (cx, cy) = (n / w, n / h);
            let nf = n as f32;
            for y in 0..h {
                for x in 0..w {
                    let mut sum = [0.0f64; 3];
                    let mut area = 0.0f64;
                    for b in 0..cy {
                        for a in 0..cx {
                            let s = ((x * cx + a) as f32 + 0.5) / nf;
                            let t = ((y * cy + b) as f32 + 0.5) / nf;
                            let wgt = poly.jacobian(s, t) as f64;
                            let v = value(s, t);
                            for k in 0..3 {
                                sum[k] += wgt * v[k] as f64;
                            }
                            area += wgt;
                        }
                    }
                    let inv = if area > 0.0 { 1.0 / area } else { 0.0 };
                    img.set(x, y, sum.map(|v| (v * inv) as f32));
                }
            }
        }
        if let Some(gather) = gather {
            // The final gather at the texels' centres ([`crate::texel_gather`]).
            let nf = n as f32;
            let centres: Vec<(f32, f32)> = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    if poly.is_triangle() {
                        let (i, j) = if x + y > n - 1 {
                            (n - 1 - y, n - 1 - x)
                        } else {
                            (x, y)
                        };
                        ((i as f32 + 1.0 / 3.0) / nf, (j as f32 + 1.0 / 3.0) / nf)
                    } else {
                        ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32)
                    }
                })
                .collect();
            let indirect = gather.indirect.as_deref();
            let b = self.gathered_radiosity(side, (root, depth), &centres, indirect);
            for (t, b) in img.texels.iter_mut().zip(b) {
                *t = b.map(|x| x.max(0.0));
            }
        }
        img
    }

    /// The radiosity pyramid of a side of input polygon `patch` (`back`: the back face of
    /// a two-sided polygon), levels coarse → fine: level 0 is 1 × 1 (the side's mean),
    /// level `k` samples the quadtree at depth `k` (module docs). `None` for an unknown
    /// side.
    pub fn radiosity_pyramid(
        &self,
        patch: usize,
        back: bool,
        ts: &TextureSettings,
    ) -> Option<Vec<Image>> {
        let side = self.side(patch, back)?.0 as usize;
        let gather = self.gather_input(ts.gather);
        let (w, h) = self.texture_size(side, ts, gather.as_ref().map(|g| &g.marks[..]));
        let levels = w.max(h).trailing_zeros();
        Some(
            (0..=levels)
                .map(|k| {
                    let shift = levels - k;
                    self.texture_level(
                        side,
                        (w >> shift).max(1),
                        (h >> shift).max(1),
                        ts.smooth,
                        gather.as_ref(),
                    )
                })
                .collect(),
        )
    }

    /// The finest level of every side, packed per object (`InputPatch::object`), objects
    /// in increasing order. Tiles are placed on shelves (tallest first, ties in patch
    /// order, so the layout is deterministic for a given geometry and settings) in an
    /// atlas whose width is a power of two; each tile has a 1-texel gutter replicating
    /// its border, so bilinear filtering stays inside the tile.
    pub fn atlases(&self, ts: &TextureSettings) -> Vec<Atlas> {
        // Live sides grouped by object, in patch order (objects removed by an update
        // have none).
        let mut by_object: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
        for i in self.side_order_of_input() {
            by_object.entry(self.sides[i].object).or_default().push(i);
        }
        let gather = self.gather_input(ts.gather);
        by_object
            .into_iter()
            .map(|(object, sides)| self.atlas(object, &sides, ts, gather.as_ref()))
            .collect()
    }

    fn gather_input(&self, how: TexelGather) -> Option<GatherInput> {
        (how != TexelGather::Off).then(|| GatherInput {
            marks: self.penumbra_marks(),
            indirect: (how == TexelGather::Direct).then(|| self.indirect_irradiance()),
        })
    }

    fn atlas(
        &self,
        object: u32,
        sides: &[usize],
        ts: &TextureSettings,
        gather: Option<&GatherInput>,
    ) -> Atlas {
        use rayon::prelude::*;
        let images: Vec<Image> = sides
            .par_iter()
            .map(|&s| {
                let (w, h) = self.texture_size(s, ts, gather.map(|g| &g.marks[..]));
                self.texture_level(s, w, h, ts.smooth, gather)
            })
            .collect();
        // Shelf packing.
        let area: u64 = images
            .iter()
            .map(|i| (i.width as u64 + 2) * (i.height as u64 + 2))
            .sum();
        let widest = images.iter().map(|i| i.width + 2).max().unwrap_or(1);
        let width = ((area as f64).sqrt().ceil() as u32)
            .max(widest)
            .next_power_of_two();
        let mut order: Vec<usize> = (0..images.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(images[i].height));
        let mut pos = vec![(0u32, 0u32); images.len()];
        let (mut x, mut y, mut shelf) = (0u32, 0u32, 0u32);
        for &i in &order {
            let (w, h) = (images[i].width + 2, images[i].height + 2);
            if x + w > width {
                y += shelf;
                x = 0;
                shelf = 0;
            }
            pos[i] = (x, y);
            x += w;
            shelf = shelf.max(h);
        }
        let height = (y + shelf).max(1);
        let mut image = Image::new(width, height);
        let mut tiles = Vec::with_capacity(images.len());
        for (i, img) in images.iter().enumerate() {
            let (gx, gy) = pos[i];
            let (x0, y0) = (gx + 1, gy + 1);
            image.blit(img, x0, y0);
            // Gutter: replicate the border (edges, then corners with the rows).
            for r in 0..img.height {
                image.set(gx, y0 + r, img.get(0, r));
                image.set(x0 + img.width, y0 + r, img.get(img.width - 1, r));
            }
            for c in 0..img.width + 2 {
                image.set(gx + c, gy, image.get(gx + c, y0));
                image.set(
                    gx + c,
                    y0 + img.height,
                    image.get(gx + c, y0 + img.height - 1),
                );
            }
            let side = &self.sides[sides[i]];
            let back = self.side(side.input as usize, true)
                == Some(crate::element::ElementId(sides[i] as u32));
            let len = side.polygon.len as usize;
            let params: [[f32; 2]; 4] = if len == 3 {
                [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
            } else {
                [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
            };
            let mut uv = [[0.0f32; 2]; 4];
            for (k, slot) in uv.iter_mut().enumerate().take(len) {
                // Side vertex k is input vertex k (front) or len−1−k (back).
                let sk = if back { len - 1 - k } else { k };
                let [s, t] = params[sk];
                *slot = [
                    (x0 as f32 + s * img.width as f32) / width as f32,
                    (y0 as f32 + t * img.height as f32) / height as f32,
                ];
            }
            tiles.push(Tile {
                patch: side.input,
                back,
                x: x0,
                y: y0,
                width: img.width,
                height: img.height,
                uv,
            });
        }
        Atlas {
            object,
            image,
            tiles,
        }
    }
}
