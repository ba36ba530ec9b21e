//! `scene.glb`: glTF 2.0 binary (Khronos glTF 2.0 specification, §4.4 "GLB File Format
//! Specification"), written by our own code. One node per object (`name` = the scene
//! object's name), one mesh with POSITION, NORMAL, TEXCOORD_0 (atlas coordinates) and
//! indices, one material with `baseColorTexture` = the object's PNG atlas (embedded in
//! the BIN chunk) and `KHR_materials_unlit` (the light is baked). Positions are world
//! coordinates (metres, +Y up, as glTF); nodes carry no transform. The nodes nest as the
//! scene's objects do: the groups above the exported objects are nodes without a mesh
//! (`extras.provis.object` their object), so a lamp attached to a desk is the desk's child.

use serde_json::{json, Value};

use crate::export::tone::TONE_MAPPING;
use crate::export::Export;

const GLB_MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const LINEAR: u32 = 9729;
const CLAMP_TO_EDGE: u32 = 33071;

/// The BIN chunk being built and its buffer views.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    /// Appends `bytes` as a new buffer view (4-byte aligned); returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while self.data.len() % 4 != 0 {
            self.data.push(0);
        }
        let mut v = json!({
            "buffer": 0,
            "byteOffset": self.data.len(),
            "byteLength": bytes.len(),
        });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// One object's vertex arrays: positions, normals, atlas coordinates, triangle indices,
/// and the positions' bounds (glTF requires them on `POSITION`).
struct MeshArrays {
    pos: Vec<f32>,
    nor: Vec<f32>,
    uv: Vec<f32>,
    idx: Vec<u32>,
    lo: [f32; 3],
    hi: [f32; 3],
}

impl MeshArrays {
    fn of(faces: &[super::Face]) -> MeshArrays {
        let (mut pos, mut nor, mut uv, mut idx) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for f in faces {
            let base = (pos.len() / 3) as u32;
            let normal = f.normal().normalize().to_array();
            for j in 0..f.len {
                let p = f.positions[j].to_array();
                for c in 0..3 {
                    lo[c] = lo[c].min(p[c]);
                    hi[c] = hi[c].max(p[c]);
                }
                pos.extend_from_slice(&p);
                nor.extend_from_slice(&normal);
                uv.extend_from_slice(&f.uv[j]);
            }
            for t in f.triangles() {
                idx.extend(t.iter().map(|&k| base + k as u32));
            }
        }
        MeshArrays {
            pos,
            nor,
            uv,
            idx,
            lo,
            hi,
        }
    }
}

/// Builds the GLB of `export`; `pngs[i]` is the encoded PNG atlas of `export.objects[i]`.
pub fn build(export: &Export<'_>, pngs: &[Vec<u8>]) -> anyhow::Result<Vec<u8>> {
    anyhow::ensure!(
        pngs.len() == export.objects.len(),
        "one PNG per object expected"
    );
    let mut bin = Bin::default();
    let (mut accessors, mut meshes, mut nodes) = (Vec::new(), Vec::new(), Vec::new());
    let (mut materials, mut textures, mut images) = (Vec::new(), Vec::new(), Vec::new());
    let provis = json!({
        "unit": "lm/m2",
        "exposure": export.exposure,
        "radiosity_per_display_unit": 1.0 / export.exposure,
        "tone_mapping": TONE_MAPPING,
    });
    // Object → its node; each node's parent object.
    let mut node_of: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut parent_of = Vec::new();
    for (o, png) in export.objects.iter().zip(pngs) {
        let faces = export.faces(o);
        if faces.is_empty() {
            continue;
        }
        let MeshArrays {
            pos,
            nor,
            uv,
            idx,
            lo,
            hi,
        } = MeshArrays::of(&faces);
        let n = pos.len() / 3;
        let mut accessor = |bin: &mut Bin,
                            bytes: Vec<u8>,
                            target,
                            ty: &str,
                            ct,
                            count,
                            mm: Option<([f32; 3], [f32; 3])>| {
            let view = bin.view(&bytes, Some(target));
            let mut a =
                json!({"bufferView": view, "componentType": ct, "count": count, "type": ty});
            if let Some((lo, hi)) = mm {
                a["min"] = json!(lo);
                a["max"] = json!(hi);
            }
            accessors.push(a);
            accessors.len() - 1
        };
        let a_pos = accessor(
            &mut bin,
            f32_bytes(&pos),
            ARRAY_BUFFER,
            "VEC3",
            FLOAT,
            n,
            Some((lo, hi)),
        );
        let a_nor = accessor(
            &mut bin,
            f32_bytes(&nor),
            ARRAY_BUFFER,
            "VEC3",
            FLOAT,
            n,
            None,
        );
        let a_uv = accessor(
            &mut bin,
            f32_bytes(&uv),
            ARRAY_BUFFER,
            "VEC2",
            FLOAT,
            n,
            None,
        );
        let idx_bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        let a_idx = accessor(
            &mut bin,
            idx_bytes,
            ELEMENT_ARRAY_BUFFER,
            "SCALAR",
            UNSIGNED_INT,
            idx.len(),
            None,
        );
        let img_view = bin.view(png, None);
        images.push(json!({"bufferView": img_view, "mimeType": "image/png", "name": o.stem}));
        textures.push(json!({"sampler": 0, "source": images.len() - 1}));
        materials.push(json!({
            "name": o.name,
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": textures.len() - 1},
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
            "extensions": {"KHR_materials_unlit": {}},
            "extras": {"provis": provis},
        }));
        meshes.push(json!({
            "name": o.name,
            "primitives": [{
                "attributes": {"POSITION": a_pos, "NORMAL": a_nor, "TEXCOORD_0": a_uv},
                "indices": a_idx,
                "material": materials.len() - 1,
                "mode": 4,
            }],
        }));
        node_of.insert(o.object, nodes.len());
        parent_of.push(o.parent);
        nodes.push(json!({
            "name": o.name,
            "mesh": meshes.len() - 1,
            "extras": {"provis": {"object": o.object, "texture": format!("textures/{}.png", o.stem)}},
        }));
    }
    // The scene's nesting: group nodes, then each node under its parent's.
    for g in &export.groups {
        node_of.insert(g.object, nodes.len());
        parent_of.push(g.parent);
        nodes.push(json!({"name": g.name, "extras": {"provis": {"object": g.object}}}));
    }
    let mut top = Vec::new();
    for (n, parent) in parent_of.iter().enumerate() {
        match parent.and_then(|p| node_of.get(&p)) {
            Some(&p) => {
                let children = &mut nodes[p]["children"];
                if children.is_null() {
                    *children = json!([]);
                }
                if let Some(c) = children.as_array_mut() {
                    c.push(json!(n));
                }
            }
            None => top.push(n),
        }
    }
    while bin.data.len() % 4 != 0 {
        bin.data.push(0);
    }
    let mut gltf = json!({
        "asset": {
            "version": "2.0",
            "generator": concat!("Provis ", env!("CARGO_PKG_VERSION")),
            "extras": {"provis": provis},
        },
        "scene": 0,
        "scenes": [{"name": "Provis radiosity solution", "nodes": top}],
        "nodes": nodes,
    });
    if !meshes.is_empty() {
        gltf["meshes"] = json!(meshes);
        gltf["materials"] = json!(materials);
        gltf["textures"] = json!(textures);
        gltf["images"] = json!(images);
        gltf["samplers"] = json!([{"magFilter": LINEAR, "minFilter": LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}]);
        gltf["accessors"] = json!(accessors);
        gltf["bufferViews"] = json!(bin.views);
        gltf["buffers"] = json!([{"byteLength": bin.data.len()}]);
        gltf["extensionsUsed"] = json!(["KHR_materials_unlit"]);
    }
    container(serde_json::to_vec(&gltf)?, &bin.data)
}

/// The GLB container: the header, the JSON chunk (`js`, padded with spaces) and the BIN
/// chunk (`bin`, already padded), glTF 2.0 §4.4.
fn container(mut js: Vec<u8>, bin: &[u8]) -> anyhow::Result<Vec<u8>> {
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let with_bin = !bin.is_empty();
    let total = 12 + 8 + js.len() + if with_bin { 8 + bin.len() } else { 0 };
    let total =
        u32::try_from(total).map_err(|_| anyhow::anyhow!("scene.glb would exceed 4 GiB"))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&js);
    if with_bin {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
    }
    Ok(out)
}

/// Splits a GLB into its JSON and BIN chunks (for tests and tools); `None` if malformed.
pub fn parse(glb: &[u8]) -> Option<(Value, &[u8])> {
    let u32_at =
        |i: usize| -> Option<u32> { Some(u32::from_le_bytes(glb.get(i..i + 4)?.try_into().ok()?)) };
    if u32_at(0)? != GLB_MAGIC || u32_at(4)? != 2 || u32_at(8)? as usize != glb.len() {
        return None;
    }
    let jl = u32_at(12)? as usize;
    if u32_at(16)? != CHUNK_JSON {
        return None;
    }
    let json: Value = serde_json::from_slice(glb.get(20..20 + jl)?).ok()?;
    let rest = 20 + jl;
    if rest == glb.len() {
        return Some((json, &[]));
    }
    let bl = u32_at(rest)? as usize;
    if u32_at(rest + 4)? != CHUNK_BIN {
        return None;
    }
    Some((json, glb.get(rest + 8..rest + 8 + bl)?))
}
