//! Modification trees (the paper's §3.1.2): a partial VRML97 file whose DEF-named nodes patch
//! the scene's objects of the same name, turned into a batch of [`Modification`]s.
//!
//! The rules, for each node of the file:
//!
//! - `DEF X Transform { … }` where `X` is a group object: the fields written (translation,
//!   rotation, scale, scaleOrientation, center) replace the object's; fields not written keep
//!   their current values. Its `children` are read with the same rules, new ones being added
//!   under `X`.
//! - `DEF X PointLight|SpotLight|DirectionalLight { … }` where `X` is a light of that kind:
//!   the fields written (on, intensity, color, location, direction, beamWidth, cutOffAngle)
//!   change.
//! - `DEF X Shape { appearance Appearance { material Material { … } } }` where `X` is a shape:
//!   the Material fields written change that object's material (copied first if shared).
//!   Replacing geometry in place is refused: remove the object and add it again.
//! - `DEF M Material { … }` where `M` is a material name: that material changes for every
//!   shape using it.
//! - `DEF X WorldInfo { info "provis:remove" }`: removes object `X` and its subtree.
//! - Any other node (named or not) whose name is not in the scene is new: it is added, with
//!   its subtree, under the nearest enclosing patched object (the root at top level).
//!
//! Everything is checked before anything changes: the result is one batch for
//! [`Scene::apply`], which is itself transactional.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{Quat, Vec3};

use crate::error::Error;
use crate::model::*;
use crate::modify::{LightPatch, MaterialPatch, Modification};
use crate::vrml::VrmlOptions;
use vrml97::{NodeRef, XNode};

/// Reads a modification tree and returns the batch it describes for `scene`.
pub fn parse(scene: &Scene, name: &Path, text: &str) -> Result<Vec<Modification>, Error> {
    parse_with(scene, name, text, &VrmlOptions::default())
}

/// [`parse`] with reader options; set `options.load.sandboxed` for trees that come from
/// users, so that neither EXTERNPROTO nor Inline reads a file.
pub fn parse_with(
    scene: &Scene,
    name: &Path,
    text: &str,
    options: &VrmlOptions,
) -> Result<Vec<Modification>, Error> {
    parse_outline(&Outline::of(scene), name, text, options)
}

/// What reading a modification tree needs of the scene it patches: its objects' names,
/// kinds and transforms, its materials' names and its units. Taken in one pass over the
/// scene, it lets a server read a user's tree (the costly part: parsing, expanding `USE`,
/// tessellating) without holding its session; the batch is then checked and applied on the
/// scene as it is by then ([`Scene::apply`] is transactional).
#[derive(Clone, Debug)]
pub struct Outline {
    root: String,
    objects: HashMap<String, Entry>,
    materials: HashSet<String>,
    units: Units,
}

#[derive(Clone, Debug)]
struct Entry {
    kind: Kind,
    source_type: String,
    transform: Transform,
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Group,
    Shape,
    Light(LightKind),
    Other,
}

impl Outline {
    /// The outline of `scene`.
    pub fn of(scene: &Scene) -> Outline {
        let objects = scene
            .objects()
            .map(|(_, o)| {
                let kind = match &o.kind {
                    ObjectKind::Group => Kind::Group,
                    ObjectKind::Shape(_) => Kind::Shape,
                    ObjectKind::Light(l) => Kind::Light(l.kind),
                    ObjectKind::Viewpoint(_) => Kind::Other,
                };
                let entry = Entry {
                    kind,
                    source_type: o.source_type.clone(),
                    transform: o.transform,
                };
                (o.name.clone(), entry)
            })
            .collect();
        Outline {
            root: scene
                .get(scene.root)
                .map(|o| o.name.clone())
                .unwrap_or_default(),
            objects,
            materials: scene.materials.iter().map(|m| m.name.clone()).collect(),
            units: scene.units,
        }
    }
}

/// [`parse_with`] against an [`Outline`] of the scene.
pub fn parse_outline(
    outline: &Outline,
    name: &Path,
    text: &str,
    options: &VrmlOptions,
) -> Result<Vec<Modification>, Error> {
    let world = vrml97::load_str(name, text, &options.load)?;
    let mut cx = Context {
        scene: outline,
        world: &world,
        base: name.parent().map(Path::to_path_buf),
        options,
        out: Vec::new(),
    };
    for node in &world.roots {
        cx.node(node, &outline.root)?;
    }
    Ok(cx.out)
}

struct Context<'a> {
    scene: &'a Outline,
    world: &'a vrml97::World,
    base: Option<std::path::PathBuf>,
    options: &'a VrmlOptions,
    out: Vec<Modification>,
}

/// True when the file wrote this field (as opposed to the schema default).
fn written(node: &XNode, field: &str) -> bool {
    node.field(field).is_some_and(|f| f.origin.is_some())
}

fn quat(r: [f32; 4]) -> Quat {
    let axis = Vec3::new(r[0], r[1], r[2]);
    if axis.length_squared() == 0.0 || !axis.is_finite() {
        Quat::IDENTITY
    } else {
        Quat::from_axis_angle(axis.normalize(), r[3])
    }
}

/// `transform` with the fields the `Transform` node wrote, or `None` when it wrote none.
fn transform_patch(node: &XNode, mut t: Transform) -> Option<Transform> {
    let mut any = false;
    if written(node, "translation") {
        t.translation = Vec3::from(node.sfvec3f("translation", [0.0; 3]));
        any = true;
    }
    if written(node, "rotation") {
        t.rotation = quat(node.sfrotation("rotation", [0.0, 0.0, 1.0, 0.0]));
        any = true;
    }
    if written(node, "scale") {
        t.scale = Vec3::from(node.sfvec3f("scale", [1.0; 3]));
        any = true;
    }
    if written(node, "scaleOrientation") {
        t.scale_orientation = quat(node.sfrotation("scaleOrientation", [0.0, 0.0, 1.0, 0.0]));
        any = true;
    }
    if written(node, "center") {
        t.center = Vec3::from(node.sfvec3f("center", [0.0; 3]));
        any = true;
    }
    any.then_some(t)
}

impl Context<'_> {
    fn err(&self, node: &XNode, message: String) -> Error {
        let loc = self.world.sources.locate(node.origin);
        Error::at(loc.path, loc.line, loc.column, message)
    }

    fn node(&mut self, node: &NodeRef, enclosing: &str) -> Result<(), Error> {
        let name = node.def.as_deref().filter(|_| node.scope.is_none());
        if node.type_name == "WorldInfo" {
            return self.world_info(node, name);
        }
        if node.type_name == "Material" {
            return self.material(node, name);
        }
        let existing = name.and_then(|n| self.scene.objects.get(n).map(|e| (n, e)));
        let Some((name, object)) = existing else {
            if !is_scene_node(&node.type_name) {
                return Ok(());
            }
            let fragment = self.fragment(node)?;
            self.out.push(Modification::AddSubtree {
                parent: enclosing.to_string(),
                subtree: Box::new(fragment),
            });
            return Ok(());
        };
        match (object.kind, node.type_name.as_str()) {
            (Kind::Group, "Transform" | "Group" | "Collision" | "Billboard" | "Anchor") => {
                if node.type_name == "Transform" {
                    if let Some(transform) = transform_patch(node, object.transform) {
                        self.out.push(Modification::SetTransform {
                            object: name.to_string(),
                            transform,
                        });
                    }
                }
                for child in node.mfnode("children") {
                    self.node(child, name)?;
                }
                Ok(())
            }
            (Kind::Light(light), "PointLight" | "SpotLight" | "DirectionalLight") => {
                self.light(node, name, &object.source_type, light)
            }
            (Kind::Shape, "Shape") => self.shape(node, name),
            _ => Err(self.err(
                node,
                format!(
                    "'{name}' is a {} in the scene and cannot be patched by a {}",
                    object.source_type, node.type_name
                ),
            )),
        }
    }

    /// A `WorldInfo` marked `provis:remove` removes the object it is DEF-named after; any
    /// other `WorldInfo` says nothing.
    fn world_info(&mut self, node: &NodeRef, name: Option<&str>) -> Result<(), Error> {
        let remove = node
            .mfstring("info")
            .iter()
            .any(|s| s.trim() == "provis:remove");
        if !remove {
            return Ok(());
        }
        let Some(name) = name else {
            return Err(self.err(node, "a provis:remove WorldInfo needs a DEF name".into()));
        };
        if !self.scene.objects.contains_key(name) {
            return Err(self.err(node, format!("cannot remove '{name}': no such object")));
        }
        self.out.push(Modification::Remove {
            object: name.to_string(),
        });
        Ok(())
    }

    /// A top-level `Material` patches the scene material it is DEF-named after.
    fn material(&mut self, node: &NodeRef, name: Option<&str>) -> Result<(), Error> {
        if let Some(name) = name {
            if self.scene.materials.contains(name) {
                let patch = material_patch(node);
                self.out.push(Modification::SetMaterial {
                    target: name.to_string(),
                    patch,
                });
                return Ok(());
            }
        }
        Err(self.err(
            node,
            format!(
                "a Material here must be DEF-named after a scene material{}",
                name.map(|n| format!(" ('{n}' is not one)"))
                    .unwrap_or_default()
            ),
        ))
    }

    /// A light node patches the scene light of its name, which must be of the same kind.
    fn light(
        &mut self,
        node: &NodeRef,
        name: &str,
        source_type: &str,
        light: LightKind,
    ) -> Result<(), Error> {
        let same_kind = matches!(
            (light, node.type_name.as_str()),
            (LightKind::Point { .. }, "PointLight")
                | (LightKind::Spot { .. }, "SpotLight")
                | (LightKind::Directional { .. }, "DirectionalLight")
        );
        if !same_kind {
            return Err(self.err(
                node,
                format!(
                    "'{name}' is a {source_type} in the scene, not a {}",
                    node.type_name
                ),
            ));
        }
        self.out.push(Modification::SetLight {
            object: name.to_string(),
            patch: light_patch(node),
        });
        Ok(())
    }

    /// A `Shape` patches the material of the scene shape of its name (its geometry cannot
    /// be replaced in place).
    fn shape(&mut self, node: &NodeRef, name: &str) -> Result<(), Error> {
        if written(node, "geometry") {
            return Err(self.err(
                node,
                format!(
                    "replacing the geometry of '{name}' in place is not supported: remove it and add it again"
                ),
            ));
        }
        let material = node.sfnode("appearance").and_then(|a| a.sfnode("material"));
        if let Some(m) = material {
            let target = m
                .def
                .as_deref()
                .filter(|d| self.scene.materials.contains(*d))
                .unwrap_or(name);
            let patch = material_patch(m);
            if !patch.is_empty() {
                self.out.push(Modification::SetMaterial {
                    target: target.to_string(),
                    patch,
                });
            }
        }
        Ok(())
    }

    /// Imports `node` and its subtree as a scene fragment, in the target scene's units.
    fn fragment(&self, node: &NodeRef) -> Result<Scene, Error> {
        let world = vrml97::World {
            sources: self.world.sources.clone(),
            document: vrml97::ast::Document {
                header: self.world.document.header.clone(),
                statements: Vec::new(),
            },
            roots: vec![node.clone()],
            routes: Vec::new(),
            warnings: Vec::new(),
        };
        let mut fragment = crate::vrml::from_world(&world, self.base.as_deref(), self.options)?;
        let units = self.scene.units;
        for m in &mut fragment.materials {
            m.exitance = m.emissive_color.map(|c| c * units.emission_scale);
        }
        let ids: Vec<ObjectId> = fragment.objects().map(|(id, _)| id).collect();
        for id in ids {
            if let Some(Object {
                kind: ObjectKind::Light(l),
                ..
            }) = fragment.get_mut(id)
            {
                match l.kind {
                    LightKind::Directional { .. } => {
                        l.illuminance = l.intensity * units.directional_illuminance
                    }
                    _ => l.luminous_flux = l.intensity * units.light_flux_scale,
                }
            }
        }
        Ok(fragment)
    }
}

/// Node types that make scene objects (others, such as NavigationInfo, are ignored).
fn is_scene_node(t: &str) -> bool {
    matches!(
        t,
        "Transform"
            | "Group"
            | "Anchor"
            | "Billboard"
            | "Collision"
            | "LOD"
            | "Switch"
            | "Inline"
            | "Shape"
            | "PointLight"
            | "SpotLight"
            | "DirectionalLight"
            | "Viewpoint"
    )
}

fn material_patch(m: &XNode) -> MaterialPatch {
    let rgb = |f: &str| written(m, f).then(|| m.sfvec3f(f, [0.0; 3]));
    let transparency = written(m, "transparency").then(|| {
        let t = m.sffloat("transparency", 0.0);
        [t, t, t]
    });
    MaterialPatch {
        reflectance: rgb("diffuseColor"),
        specular: rgb("specularColor"),
        transmittance: transparency,
        shininess: written(m, "shininess").then(|| m.sffloat("shininess", 0.2)),
        emissive_color: rgb("emissiveColor"),
        exitance: None,
    }
}

fn light_patch(l: &XNode) -> LightPatch {
    let v3 = |f: &str| written(l, f).then(|| Vec3::from(l.sfvec3f(f, [0.0; 3])));
    LightPatch {
        on: written(l, "on").then(|| l.sfbool("on", true)),
        intensity: written(l, "intensity").then(|| l.sffloat("intensity", 1.0)),
        color: written(l, "color").then(|| l.sfvec3f("color", [1.0; 3])),
        location: v3("location"),
        direction: v3("direction"),
        beam_width: written(l, "beamWidth")
            .then(|| l.sffloat("beamWidth", std::f32::consts::FRAC_PI_2)),
        cut_off_angle: written(l, "cutOffAngle")
            .then(|| l.sffloat("cutOffAngle", std::f32::consts::FRAC_PI_4)),
    }
}
