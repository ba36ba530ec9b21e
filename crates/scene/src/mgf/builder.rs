//! The description → the scene model, as RenderPark's MGF reader builds its patches: faces
//! split into planar convex triangles and quads (the `faces` submodule), one scene material
//! per MGF material version, one [`Shape`] object per run of consecutive faces with the same
//! (object, material), points turned into the scene's +Y-up frame.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use crate::model::{
    Material, MaterialId, Mesh, Object, ObjectId, ObjectKind, Polygon, Scene, Shape, Warning,
};

use super::color::Color;
use super::description::{At, Face, Item, MgfMaterial, Sink};
use super::faces;
use super::options::{Options, Stats, UpAxis};

/// The faces of one shape object being collected.
struct Run {
    parent: ObjectId,
    material: MaterialId,
    material_name: String,
    two_sided: bool,
    mesh: Mesh,
    dedupe: HashMap<[u32; 3], u32>,
    defined_at: String,
}

/// A counted warning: how many, and the first message and location.
struct Counted {
    count: u32,
    message: String,
    location: Option<String>,
}

/// Builds a scene from the parser's items.
pub(crate) struct Builder {
    scene: Scene,
    stats: Stats,
    /// Which MGF axis is up.
    up: UpAxis,
    /// Scene material and name of each MGF material version.
    mat_ids: HashMap<u64, (MaterialId, String)>,
    /// How many scene materials each MGF material name gave (later ones are `name#k`).
    mat_names: HashMap<String, u32>,
    /// Open objects, innermost last.
    objs: Vec<ObjectId>,
    run: Option<Run>,
    counted: Vec<(String, Counted)>,
}

/// The scene frame: MGF Z-up → scene Y-up (or unchanged for a Y-up file).
fn to_scene(p: DVec3, up: UpAxis) -> Vec3 {
    match up {
        UpAxis::Z => Vec3::new(p.x as f32, p.z as f32, (-p.y) as f32),
        UpAxis::Y => Vec3::new(p.x as f32, p.y as f32, p.z as f32),
    }
}

impl Sink for Builder {
    fn item(&mut self, item: Item) {
        match item {
            Item::Open { name, source, at } => self.open(&name, source, at),
            Item::Close { at } => {
                self.flush();
                if self.objs.pop().is_none() {
                    self.scene
                        .warn("unbalanced-context", "`o` without an open object", Some(at));
                }
            }
            Item::CloseTo { depth } => {
                self.flush();
                self.objs.truncate(depth);
            }
            Item::Face(face) => self.face(face),
            Item::Warn {
                code,
                message,
                location,
            } => self.scene.warn(code, message, location),
            Item::Counted {
                code,
                message,
                location,
            } => self.warn_counted(code, message, Some(location)),
        }
    }

    fn polygons(&self) -> usize {
        self.stats.polygons
    }
}

impl Builder {
    /// An empty scene to build into.
    pub fn new(options: &Options) -> Builder {
        Builder {
            scene: Scene::new("root"),
            stats: Stats::default(),
            up: options.up,
            mat_ids: HashMap::new(),
            mat_names: HashMap::new(),
            objs: Vec::new(),
            run: None,
            counted: Vec::new(),
        }
    }

    /// Ends the last shape run, warns about objects left open and adds the counted warnings.
    /// The statistics are the builder's: polygons and what became of the faces.
    pub fn finish(mut self) -> (Scene, Stats) {
        self.flush();
        if !self.objs.is_empty() {
            self.scene.warn(
                "unbalanced-context",
                format!("{} object context(s) left open at the end", self.objs.len()),
                None,
            );
            self.objs.clear();
        }
        for (code, c) in std::mem::take(&mut self.counted) {
            self.scene.warnings.push(Warning {
                code,
                message: if c.count > 1 {
                    format!("{} (and {} more)", c.message, c.count - 1)
                } else {
                    c.message
                },
                location: c.location,
                count: c.count,
            });
        }
        (self.scene, self.stats)
    }

    fn warn_counted(&mut self, code: &str, message: String, location: Option<String>) {
        if let Some((_, c)) = self.counted.iter_mut().find(|(k, _)| k == code) {
            c.count += 1;
            return;
        }
        self.counted.push((
            code.to_string(),
            Counted {
                count: 1,
                message,
                location,
            },
        ));
    }

    fn parent(&self) -> ObjectId {
        self.objs.last().copied().unwrap_or(self.scene.root)
    }

    /// A group object under the innermost open one, which becomes the innermost.
    fn open(&mut self, name: &str, source: &'static str, at: Option<String>) {
        self.flush();
        let name = self.scene.unique_name(name);
        let parent = self.parent();
        let object = Object::new(name, ObjectKind::Group, source).defined_at(at);
        if let Some(id) = self.scene.insert(parent, object) {
            self.objs.push(id);
        }
    }

    /// The scene material of an MGF material (one per material version).
    fn material_id(
        &mut self,
        m: &MgfMaterial,
        mgf_name: Option<&str>,
        at: &At,
    ) -> (MaterialId, String, bool) {
        if let Some((id, name)) = self.mat_ids.get(&m.version) {
            return (*id, name.clone(), m.sides == 2);
        }
        let base = mgf_name.unwrap_or("unnamed").to_string();
        let k = self.mat_names.entry(base.clone()).or_insert(0);
        *k += 1;
        let name = if *k == 1 { base } else { format!("{base}#{k}") };
        let (material, clipped, scaled) =
            convert_material(m, &name, self.scene.units.emission_scale);
        if clipped {
            self.warn_counted(
                "colour-out-of-gamut",
                format!("material `{name}`: colour outside the Rec. 709 gamut, clipped"),
                Some(at.to_string()),
            );
        }
        if scaled {
            self.warn_counted(
                "material-clipped",
                format!("material `{name}`: reflectance or transmittance reaches 1, scaled down"),
                Some(at.to_string()),
            );
        }
        let id = self.scene.add_material(material);
        self.mat_ids.insert(m.version, (id, name.clone()));
        (id, name, m.sides == 2)
    }

    /// Ends the current shape run, inserting its shape object.
    fn flush(&mut self) {
        let Some(run) = self.run.take() else { return };
        if run.mesh.polygons.is_empty() {
            return;
        }
        let pname = self
            .scene
            .get(run.parent)
            .filter(|_| run.parent != self.scene.root)
            .map(|o| o.name.clone());
        let wanted = match pname {
            Some(p) => format!("{p}:{}", run.material_name),
            None => run.material_name.clone(),
        };
        let name = self.scene.unique_name(&wanted);
        self.scene.insert(
            run.parent,
            Object::new(
                name,
                ObjectKind::Shape(Shape {
                    mesh: run.mesh,
                    material: run.material,
                    two_sided: run.two_sided,
                }),
                "MGF f",
            )
            .defined_at(Some(run.defined_at)),
        );
    }

    /// A face: split into triangles and quads (or dropped), counted, added to the run.
    fn face(&mut self, face: Face) {
        let vs = &face.vertices;
        let s = faces::split(vs, face.from_primitive);
        if s.degenerate {
            self.stats.degenerate_faces += 1;
            self.warn_counted(
                "degenerate-polygon",
                "degenerate face dropped".into(),
                Some(face.at.to_string()),
            );
            return;
        }
        if s.large {
            self.stats.large_faces += 1;
            self.warn_counted(
                "large-face",
                format!(
                    "face of {} vertices (more than {}) fan-split; RenderPark would drop it",
                    vs.len(),
                    faces::MAX_EAR_CLIP
                ),
                Some(face.at.to_string()),
            );
        }
        if s.misbuilt {
            self.stats.misbuilt_faces += 1;
            self.warn_counted(
                "misbuilt-polygon",
                "face could not be fully triangulated (self-intersecting or non-planar?); part of it dropped"
                    .into(),
                Some(face.at.to_string()),
            );
        }
        self.stats.zero_area_ears += s.zero_ears;
        let pts: Vec<DVec3> = vs.iter().map(|v| v.p).collect();
        self.add_polygons(&face, &pts, &s.polygons);
    }

    /// Adds polygons (MGF-frame points) to the current run.
    fn add_polygons(&mut self, face: &Face, pts: &[DVec3], polys: &[([usize; 4], u8)]) {
        if polys.is_empty() {
            return;
        }
        let (material, material_name, two_sided) =
            self.material_id(&face.material, face.material_name.as_deref(), &face.at);
        let emitter = self.scene.material(material).is_emitter();
        let parent = self.parent();
        let same = self.run.as_ref().is_some_and(|r| {
            r.parent == parent && r.material == material && r.two_sided == two_sided
        });
        if !same {
            self.flush();
            self.run = Some(Run {
                parent,
                material,
                material_name,
                two_sided,
                mesh: Mesh::default(),
                dedupe: HashMap::new(),
                defined_at: face.at.to_string(),
            });
        }
        let rev = face.reversed;
        let Some(run) = self.run.as_mut() else { return };
        for (ix, len) in polys {
            let mut out = [0u32; 4];
            let n = *len as usize;
            for k in 0..n {
                let src = if rev { ix[n - 1 - k] } else { ix[k] };
                let p = to_scene(pts[src], self.up);
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                let next = run.mesh.positions.len() as u32;
                let i = *run.dedupe.entry(key).or_insert(next);
                if i == next {
                    run.mesh.positions.push(p);
                }
                out[k] = i;
            }
            run.mesh.polygons.push(if n == 3 {
                Polygon::tri(out[0], out[1], out[2])
            } else {
                Polygon::quad(out[0], out[1], out[2], out[3])
            });
            if n == 3 {
                self.stats.triangles += 1;
            } else {
                self.stats.quads += 1;
            }
            self.stats.polygons += 1;
            if emitter {
                self.stats.emitter_polygons += 1;
            }
        }
    }
}

/// An MGF material as a scene material named `name`: colours in linear Rec. 709, ρ +
/// specular (and the transmittances) scaled down when a channel would reach 1, as RenderPark
/// does; `emission_scale` is the scene's. Also says whether a colour was clipped to the gamut
/// and whether the coefficients were scaled.
fn convert_material(m: &MgfMaterial, name: &str, emission_scale: f32) -> (Material, bool, bool) {
    let mut clipped = false;
    let mut col = |c: &Color, y: f64| {
        let (rgb, cl) = c.rgb(y);
        clipped |= cl;
        rgb
    };
    let mut rd = col(&m.rd_c, m.rd);
    let mut rs = col(&m.rs_c, m.rs);
    let mut td = col(&m.td_c, m.td);
    let mut ts = col(&m.ts_c, m.ts);
    let ed = col(&m.ed_c, m.ed);
    let limit = 1.0 - 1e-6f32;
    let mut scaled = false;
    for (a, b) in [(&mut rd, &mut rs), (&mut td, &mut ts)] {
        let mx = (0..3).map(|k| a[k] + b[k]).fold(0.0f32, f32::max);
        if mx > limit {
            let f = limit / mx;
            for k in 0..3 {
                a[k] *= f;
                b[k] *= f;
            }
            scaled = true;
        }
    }
    let s = emission_scale;
    let shininess = if m.rs > 0.0 {
        if m.rs_a > 0.0 {
            (((0.6 / m.rs_a).powi(2) / 128.0) as f32).min(1.0)
        } else {
            1.0
        }
    } else {
        0.0
    };
    let material = Material {
        name: name.to_string(),
        reflectance: rd,
        specular: rs,
        transmittance: [td[0] + ts[0], td[1] + ts[1], td[2] + ts[2]],
        shininess,
        emissive_color: if s > 0.0 { ed.map(|e| e / s) } else { [0.0; 3] },
        exitance: ed,
    };
    (material, clipped, scaled)
}
