//! `/api/scene`: the scene triangulated for display, every side of every world polygon
//! with its atlas coordinates ([`Face::side`], as the exports build them).

use std::collections::HashMap;

use scene::Scene;
use serde::{Deserialize, Serialize};

use crate::export::Face;
use crate::lighting::{Layout, SideKey};
use crate::session::Hidden;

/// One object of `/api/scene`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshObject {
    /// The object's unique name.
    pub name: String,
    /// Its parent's name.
    pub parent: Option<String>,
    /// Logical name of its radiosity texture (the object's name).
    pub texture: String,
    /// World matrix, column-major.
    pub world: [f32; 16],
    /// World-space triangle vertices, 3 floats each.
    pub positions: Vec<f32>,
    /// Unit normal per vertex.
    pub normals: Vec<f32>,
    /// Atlas coordinates per vertex (glTF convention).
    pub uvs: Vec<f32>,
    /// Reflectance ρ per vertex (linear RGB).
    pub reflectance: Vec<f32>,
    /// Self-emitted exitance per vertex, lm/m².
    pub exitance: Vec<f32>,
}

/// The body of `/api/scene`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneMesh {
    /// The scene revision described.
    pub scene_revision: u64,
    /// Objects with polygons, in scene order.
    pub objects: Vec<MeshObject>,
}

/// Triangulates the scene for display: every side of every world polygon, with the
/// texture coordinates of `layout` (zero where a side has none yet).
pub fn scene_mesh(scene: &Scene, layout: &Layout) -> SceneMesh {
    scene_mesh_without(scene, layout, &Hidden::default())
}

/// [`scene_mesh`] without the objects of `hidden` (those a `see` rule hides from the
/// requester).
pub fn scene_mesh_without(scene: &Scene, layout: &Layout, hidden: &Hidden) -> SceneMesh {
    let mut objects: Vec<MeshObject> = Vec::new();
    let mut index: HashMap<u32, usize> = HashMap::new();
    for p in scene.world_polygons() {
        let Some(object) = scene.get(p.object) else {
            continue;
        };
        if hidden.contains(&object.name) {
            continue;
        }
        let slot = *index.entry(p.object.0).or_insert_with(|| {
            objects.push(MeshObject {
                name: object.name.clone(),
                parent: object
                    .parent
                    .and_then(|q| scene.get(q))
                    .map(|q| q.name.clone()),
                texture: object.name.clone(),
                world: scene.world_transform(p.object).to_cols_array(),
                ..MeshObject::default()
            });
            objects.len() - 1
        });
        let mesh = &mut objects[slot];
        let sides_uv = layout.get(&object.name);
        let material = scene.material(p.material);
        let sides: &[bool] = if p.two_sided {
            &[false, true]
        } else {
            &[false]
        };
        for &back in sides {
            let uv = sides_uv
                .and_then(|m| {
                    m.get(&SideKey {
                        polygon: p.index,
                        back,
                    })
                })
                .copied()
                .unwrap_or_default();
            let Some(face) = Face::side(&p.vertices[..p.len as usize], &uv, back) else {
                continue;
            };
            // The scene's own normal, exactly negated for the back.
            let normal = if back { -p.normal } else { p.normal };
            for triangle in face.triangles() {
                for &k in triangle {
                    mesh.positions
                        .extend_from_slice(&face.positions[k].to_array());
                    mesh.normals.extend_from_slice(&normal.to_array());
                    mesh.uvs.extend_from_slice(&face.uv[k]);
                    mesh.reflectance.extend_from_slice(&material.reflectance);
                    mesh.exitance.extend_from_slice(&material.exitance);
                }
            }
        }
    }
    SceneMesh {
        scene_revision: scene.revision,
        objects,
    }
}
