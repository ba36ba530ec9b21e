//! The faces to draw: one side of a polygon with its atlas coordinates, shared by the
//! exports and the server's `/api/scene`.

use glam::Vec3;
use radiosity::{Input, Tile};

/// One face to draw: a side of a polygon in drawing order (counter-clockwise seen from
/// the side's front), with its atlas coordinates (glTF convention, `v` down rows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    /// World positions; first `len` used.
    pub positions: [Vec3; 4],
    /// Texture coordinates of those positions.
    pub uv: [[f32; 2]; 4],
    /// 3 or 4.
    pub len: usize,
}

impl Face {
    /// A side of the polygon `vertices` (3 or 4, counter-clockwise seen from the front)
    /// whose vertex `k` has the atlas coordinates `uv[k]` ([`radiosity::Tile::uv`]). The
    /// back (`back`) is the polygon with its vertices reversed, each keeping its own
    /// coordinates. `None` for fewer than 3 or more than 4 vertices.
    pub fn side(vertices: &[Vec3], uv: &[[f32; 2]; 4], back: bool) -> Option<Face> {
        let len = vertices.len();
        if !(3..=4).contains(&len) {
            return None;
        }
        let mut positions = [Vec3::ZERO; 4];
        let mut face_uv = [[0.0f32; 2]; 4];
        for j in 0..len {
            let k = if back { len - 1 - j } else { j };
            positions[j] = vertices[k];
            face_uv[j] = uv[k];
        }
        Some(Face {
            positions,
            uv: face_uv,
            len,
        })
    }

    /// The face of an atlas tile (`None` if its patch is not in `input` or is
    /// degenerate).
    pub fn of(input: &Input, tile: &Tile) -> Option<Face> {
        let p = input.patches.get(tile.patch as usize)?;
        let face = Face::side(p.vertices.get(..p.len as usize)?, &tile.uv, tile.back)?;
        let normal = face.normal();
        (normal.is_finite() && normal.length_squared() >= 0.5).then_some(face)
    }

    /// Unit normal of the side, from its drawing order (Newell's method; zero when
    /// degenerate).
    pub fn normal(&self) -> Vec3 {
        radiosity::geometry::Polygon::new(&self.positions[..self.len]).normal
    }

    /// Triangles as vertex indices into `positions`: one, or two for a quad (fan from
    /// vertex 0; quads are convex).
    pub fn triangles(&self) -> &'static [[usize; 3]] {
        if self.len == 4 {
            &[[0, 1, 2], [0, 2, 3]]
        } else {
            &[[0, 1, 2]]
        }
    }
}
