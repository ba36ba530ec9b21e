//! Pictures of a lighting solution (`provis render`, docs/render.md): a pinhole camera's
//! ray per pixel centre, the first surface it meets ([`trace`]), and that surface's
//! luminance towards the camera; a ray that leaves the scene sees the sky's luminance in
//! its direction when the scene has one (`provis:sky`), else black.
//!
//! Every surface is Lambertian, so its luminance in any direction is its radiosity over π:
//!
//! ```text
//! L = B / π = (ρ E + M) / π          per channel, cd/m² (B, E, M in lm/m²)
//! ```
//!
//! with two ways of knowing `B` at the point seen ([`Shading`]):
//!
//! - [`Shading::Gather`]: `E` gathered at the point itself (the final gather of
//!   `radiosity::Solver::illuminance`: every emitter's direct light exact with its shadows,
//!   the reflected light from the hierarchical solution), `ρ` and `M` of its material — the
//!   accurate picture, to compare with Radiance;
//! - [`Shading::Textures`]: the radiosity textures (`radiosity::Solver::atlases`: the
//!   smooth reconstruction of the elements' `B`, and with `gather` the direct light's
//!   detail gathered at the texels of shadowed elements, docs/textures.md), filtered
//!   bilinearly at the point: what the viewer shows;
//! - [`Shading::Elements`]: `B` of the element under the point (its mean with the constant
//!   basis, its linear function with the linear basis: `radiosity::Solver::radiosity_at`),
//!   the solution as it is, blocks and all.
//!
//! The camera (Radiance's `-vtv` perspective view): eye `e`, target `c`, up +Y, a vertical
//! full angle `fov_v`, the horizontal one `fov_h = 2 atan(tan(fov_v / 2) · w / h)`; the ray
//! through pixel `(i, j)` (column from the left, row from the top) has the direction
//! `f + x r + y u`, `x = (2 (i + ½) / w − 1) tan(fov_h / 2)`, `y = (1 − 2 (j + ½) / h)
//! tan(fov_v / 2)`, for the unit forward `f`, right `r = f × up` and up `u = r × f`.

pub mod hdr;
pub mod trace;

use glam::Vec3;
use radiosity::Image;
use rayon::prelude::*;
use scene::Scene;

pub use trace::{Hit, Tracer};

/// How far above the surface the illuminance is gathered, m (so that the surface does
/// not shadow its own point).
const LIFT: f32 = 1e-3;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye, m.
    pub eye: Vec3,
    /// Point looked at, m.
    pub target: Vec3,
    /// Vertical full field of view, degrees.
    pub fov_deg: f32,
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
}

impl Camera {
    /// Checks the camera: a direction (eye ≠ target), not straight up or down (the up
    /// vector is +Y), a field of view in (0°, 179°), a size of at least 1 × 1 and at most
    /// 8192 × 8192.
    pub fn validate(&self) -> Result<(), String> {
        let f = self.target - self.eye;
        if !(f.is_finite() && self.eye.is_finite()) {
            return Err("the camera's numbers must be finite".into());
        }
        if f.length() < 1e-6 {
            return Err("the eye and the target are the same point".into());
        }
        if f.normalize().cross(Vec3::Y).length() < 1e-4 {
            return Err(
                "the camera looks straight up or down: turn it a little (its up is +Y)".into(),
            );
        }
        if !(self.fov_deg > 0.0 && self.fov_deg < 179.0) {
            return Err(format!(
                "a field of view of {}° is not in (0, 179)",
                self.fov_deg
            ));
        }
        if !(1..=8192).contains(&self.width) || !(1..=8192).contains(&self.height) {
            return Err(format!(
                "{} × {} pixels: each side must be 1 to 8192",
                self.width, self.height
            ));
        }
        Ok(())
    }

    /// The horizontal full field of view, degrees.
    pub fn fov_h_deg(&self) -> f32 {
        let half = (self.fov_deg.to_radians() / 2.0).tan() * self.width as f32 / self.height as f32;
        2.0 * half.atan().to_degrees()
    }

    /// The unit direction of the ray through the centre of pixel `(i, j)`.
    pub fn ray(&self, i: u32, j: u32) -> Vec3 {
        let f = (self.target - self.eye).normalize();
        let r = f.cross(Vec3::Y).normalize();
        let u = r.cross(f);
        let tv = (self.fov_deg.to_radians() / 2.0).tan();
        let th = tv * self.width as f32 / self.height as f32;
        let x = (2.0 * (i as f32 + 0.5) / self.width as f32 - 1.0) * th;
        let y = (1.0 - 2.0 * (j as f32 + 0.5) / self.height as f32) * tv;
        (f + x * r + y * u).normalize()
    }

    /// Radiance's view options for the same view (`rpict`, `vwrays`).
    pub fn radiance_view(&self) -> String {
        let d = (self.target - self.eye).normalize();
        format!(
            "-vtv -vp {} {} {} -vd {} {} {} -vu 0 1 0 -vh {} -vv {}",
            self.eye.x,
            self.eye.y,
            self.eye.z,
            d.x,
            d.y,
            d.z,
            self.fov_h_deg(),
            self.fov_deg
        )
    }
}

/// A `Viewpoint` of a scene as a camera.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneView {
    /// Its object's name (the DEF name).
    pub name: String,
    /// Its `description`.
    pub description: String,
    /// The camera.
    pub camera: Camera,
}

/// The scene's active viewpoints, in the scene's order, as cameras of `w × h` pixels:
/// the position and direction in world coordinates, VRML's `fieldOfView` as the angle of
/// the picture's smaller side (ISO/IEC 14772-1 §6.53). The up vector is +Y, whatever the
/// viewpoint's roll.
pub fn viewpoints(scene: &Scene, (w, h): (u32, u32)) -> Vec<SceneView> {
    let mut out = Vec::new();
    for (id, o) in scene.objects() {
        let scene::ObjectKind::Viewpoint(v) = &o.kind else {
            continue;
        };
        if !scene.is_active(id) {
            continue;
        }
        let world = scene.world_transform(id);
        let eye = world.transform_point3(v.position);
        let dir = world
            .transform_vector3(v.orientation * Vec3::NEG_Z)
            .normalize();
        let fov = if w >= h {
            v.field_of_view
        } else {
            2.0 * ((v.field_of_view / 2.0).tan() * h as f32 / w as f32).atan()
        };
        out.push(SceneView {
            name: o.name.clone(),
            description: v.description.clone(),
            camera: Camera {
                eye,
                target: eye + dir,
                fov_deg: fov.to_degrees(),
                width: w,
                height: h,
            },
        });
    }
    out
}

/// Where a pixel's luminance comes from (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shading {
    /// The illuminance gathered at the point.
    Gather,
    /// The radiosity textures made with these settings, sampled bilinearly at the point
    /// as a GPU samples them.
    Textures(radiosity::TextureSettings),
    /// The radiosity of the element under the point.
    Elements,
}

/// The texture of `tile` in `atlas` at the side's parameters `(s, t)`, filtered
/// bilinearly between texel centres (clamped to the tile: the gutter replicates its
/// border), as the viewer's GPU samples it.
fn sample(atlas: &radiosity::Atlas, tile: &radiosity::Tile, s: f32, t: f32) -> [f32; 3] {
    let fx = (s * tile.width as f32 - 0.5).clamp(0.0, (tile.width - 1) as f32);
    let fy = (t * tile.height as f32 - 0.5).clamp(0.0, (tile.height - 1) as f32);
    let (x0, y0) = (fx.floor() as u32, fy.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(tile.width - 1), (y0 + 1).min(tile.height - 1));
    let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
    let at = |x: u32, y: u32| atlas.image.get(tile.x + x, tile.y + y);
    let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
    [0, 1, 2].map(|k| {
        (1.0 - ay) * ((1.0 - ax) * a[k] + ax * b[k]) + ay * ((1.0 - ax) * c[k] + ax * d[k])
    })
}

/// A rendered picture: luminance per channel, cd/m², and which pixels saw something.
pub struct Picture {
    /// The pixels, row 0 at the top.
    pub image: Image,
    /// For each pixel, whether its ray met a surface or the sky (the others are black).
    pub hit: Vec<bool>,
}

/// The picture of `scene` lit by `solver` (solved from `radiosity::from_scene(scene)`)
/// through `camera`.
pub fn render(
    scene: &Scene,
    solver: &radiosity::Solver,
    camera: &Camera,
    shading: Shading,
) -> Picture {
    let polygons = scene.world_polygons();
    let tracer = Tracer::new(&polygons);
    // A ray out of the scene sees the sky, if there is one (docs/daylight.md).
    let sky = scene.sky.as_ref().and_then(|s| s.sky().ok());
    let (w, h) = (camera.width, camera.height);
    // With textures: every side's tile, by (input polygon, back face).
    let atlases = match shading {
        Shading::Textures(ts) => solver.atlases(&ts),
        _ => Vec::new(),
    };
    let tiles: std::collections::HashMap<(u32, bool), (usize, usize)> = (atlases.iter())
        .enumerate()
        .flat_map(|(a, atlas)| {
            (atlas.tiles.iter())
                .enumerate()
                .map(move |(k, t)| ((t.patch, t.back), (a, k)))
        })
        .collect();
    let pixels: Vec<Option<[f32; 3]>> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let dir = camera.ray(k % w, k / w);
            let Some(hit) = tracer.first_hit(camera.eye, dir) else {
                let l = sky.as_ref()?.luminance(dir.as_dvec3().to_array()) as f32;
                return Some([l; 3]);
            };
            let p = &polygons[hit.polygon as usize];
            let front = p.normal.dot(dir) < 0.0;
            if !front && !p.two_sided {
                // The back of a one-sided surface: nothing leaves it this way.
                return Some([0.0; 3]);
            }
            let material = scene.material(p.material);
            let b = match shading {
                Shading::Gather => {
                    let n = if front { p.normal } else { -p.normal };
                    let e = solver.illuminance(hit.point + n * LIFT, n);
                    [0, 1, 2].map(|c| material.reflectance[c] * e[c] + material.exitance[c])
                }
                Shading::Textures(_) => {
                    let (s, t) = trace::parameters(&p.vertices[..p.len as usize], hit.point);
                    let tile = tiles.get(&(hit.polygon, !front));
                    tile.map_or([0.0; 3], |&(a, k)| {
                        sample(&atlases[a], &atlases[a].tiles[k], s, t)
                    })
                }
                Shading::Elements => {
                    let (s, t) = trace::parameters(&p.vertices[..p.len as usize], hit.point);
                    solver
                        .radiosity_at(hit.polygon as usize, !front, s, t)
                        .unwrap_or([0.0; 3])
                }
            };
            Some(b.map(|v| v / std::f32::consts::PI))
        })
        .collect();
    let mut image = Image::new(w, h);
    let mut hit = vec![false; pixels.len()];
    for (k, p) in pixels.into_iter().enumerate() {
        if let Some(v) = p {
            image.texels[k] = v;
            hit[k] = true;
        }
    }
    Picture { image, hit }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: Vec3::new(0.0, 1.0, 3.0),
            target: Vec3::new(0.0, 1.0, 0.0),
            fov_deg: 60.0,
            width: 40,
            height: 30,
        }
    }

    #[test]
    fn rays_span_the_field_of_view() {
        let c = camera();
        // The centre column and row look along the axis, the edges at half the angles.
        let d = c.ray(20, 15);
        assert!(d.z < -0.99, "{d}");
        // Pixel centres are spaced evenly in tangent (a flat image plane).
        let top = c.ray(20, 0);
        let tan_v = 30f32.to_radians().tan() * (1.0 - 1.0 / 30.0);
        assert!((top.y / -top.z - tan_v).abs() < 1e-4, "{top}");
        let right = c.ray(39, 15);
        let tan_h = (c.fov_h_deg().to_radians() / 2.0).tan() * (1.0 - 1.0 / 40.0);
        assert!((right.x / -right.z - tan_h).abs() < 1e-4, "{right}");
        // 4:3 at 60° vertical: tan(h/2) = 4/3 tan 30°.
        assert!((c.fov_h_deg() - 75.1782).abs() < 1e-3, "{}", c.fov_h_deg());
        assert!(c.radiance_view().contains("-vv 60"));
        assert!(c.validate().is_ok());
        let up = Camera {
            target: Vec3::new(0.0, 5.0, 3.0),
            ..c
        };
        assert!(up.validate().unwrap_err().contains("straight up"));
        let wide = Camera {
            fov_deg: 180.0,
            ..c
        };
        assert!(wide.validate().is_err());
    }
}
