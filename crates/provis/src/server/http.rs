//! The HTTP routes besides the WebSocket: the scene for display, the lighting status and
//! the radiosity textures (formats in viewer/SERVER_API.md).

use std::collections::HashMap;
use std::io::Write;

use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use radiosity::Image;
use scene::Scene;
use serde::{Deserialize, Serialize};

use super::hub::lock;
use super::AppState;
use crate::lighting::Layout;

/// The first four bytes of a texture served by `/textures/{name}/{version}`.
pub const TEXTURE_MAGIC: &[u8; 4] = b"PVTX";

/// Texel encodings of `/textures/{name}/{version}` (the header's format field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum TextureFormat {
    /// RGBA, 32-bit floats (little-endian), A = 1.
    RgbaF32 = 1,
    /// RGBA, IEEE 754 half floats (little-endian), A = 1.
    RgbaF16 = 2,
}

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
    let mut objects: Vec<MeshObject> = Vec::new();
    let mut index: HashMap<u32, usize> = HashMap::new();
    for p in scene.world_polygons() {
        let Some(object) = scene.get(p.object) else {
            continue;
        };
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
        let len = p.len as usize;
        let sides: &[bool] = if p.two_sided {
            &[false, true]
        } else {
            &[false]
        };
        for &back in sides {
            let uv = sides_uv
                .and_then(|m| m.get(&(p.index, back)))
                .copied()
                .unwrap_or_default();
            // The back face: input vertices in reverse order, each keeping its coordinates
            // (radiosity::Tile::uv).
            let order: [usize; 4] = if back {
                let mut o = [0; 4];
                for (k, slot) in o.iter_mut().enumerate().take(len) {
                    *slot = len - 1 - k;
                }
                o
            } else {
                [0, 1, 2, 3]
            };
            let normal = if back { -p.normal } else { p.normal };
            for fan in 1..len - 1 {
                for k in [0, fan, fan + 1] {
                    let v = order[k];
                    mesh.positions.extend_from_slice(&p.vertices[v].to_array());
                    mesh.normals.extend_from_slice(&normal.to_array());
                    mesh.uvs.extend_from_slice(&uv[v]);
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

/// Encodes an atlas for `/textures/…`: the 16-byte header (magic, width, height, format,
/// little-endian u32s) then the RGBA texels, row 0 first.
pub fn encode_texture(image: &Image, format: TextureFormat) -> Vec<u8> {
    let per_value = match format {
        TextureFormat::RgbaF32 => 4,
        TextureFormat::RgbaF16 => 2,
    };
    let mut out = Vec::with_capacity(16 + image.texels.len() * 4 * per_value);
    out.extend_from_slice(TEXTURE_MAGIC);
    out.extend_from_slice(&image.width.to_le_bytes());
    out.extend_from_slice(&image.height.to_le_bytes());
    out.extend_from_slice(&(format as u32).to_le_bytes());
    for t in &image.texels {
        let rgba = [t[0], t[1], t[2], 1.0];
        for x in rgba {
            match format {
                TextureFormat::RgbaF32 => out.extend_from_slice(&x.to_le_bytes()),
                TextureFormat::RgbaF16 => out.extend_from_slice(&f16_bits(x).to_le_bytes()),
            }
        }
    }
    out
}

/// IEEE 754 binary16 of `x`, rounded to nearest even; overflow gives ±∞, NaN stays NaN.
pub fn f16_bits(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        // Subnormal half (or zero): shift the mantissa with its implicit 1.
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rest = m & ((1 << shift) - 1);
        let mid = 1 << (shift - 1);
        let round = rest > mid || (rest == mid && half & 1 == 1);
        return sign | (half + round as u32) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rest = man & 0x1fff;
    let round = rest > 0x1000 || (rest == 0x1000 && half & 1 == 1);
    // A carry out of the mantissa bumps the exponent, up to ∞: still correct.
    sign | (half + round as u32) as u16
}

/// An 8-bit sRGB PNG of an atlas, exposed so its brightest texel is white.
pub fn encode_png(image: &Image) -> Vec<u8> {
    let peak = image
        .texels
        .iter()
        .flat_map(|t| t.iter().copied())
        .filter(|x| x.is_finite())
        .fold(0.0f32, f32::max);
    let scale = if peak > 0.0 { 1.0 / peak } else { 0.0 };
    let srgb = |x: f32| {
        let x = (x * scale).clamp(0.0, 1.0);
        let y = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (y * 255.0 + 0.5) as u8
    };
    let mut raw = Vec::with_capacity((image.width as usize * 3 + 1) * image.height as usize);
    for row in image.texels.chunks(image.width.max(1) as usize) {
        raw.push(0); // filter: none
        for t in row {
            raw.extend_from_slice(&[srgb(t[0]), srgb(t[1]), srgb(t[2])]);
        }
    }
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    // Writing into a Vec cannot fail.
    let _ = z.write_all(&raw);
    let idat = z.finish().unwrap_or_default();
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend_from_slice(&image.width.to_be_bytes());
    ihdr.extend_from_slice(&image.height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit, RGB, deflate, no filter, no interlace
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    for (kind, data) in [
        (b"IHDR", &ihdr[..]),
        (b"IDAT", &idat[..]),
        (b"IEND", &[][..]),
    ] {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    out
}

/// CRC-32 (ISO 3309, the PNG chunk checksum).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                0xedb8_8320 ^ (crc >> 1)
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn json<T: Serialize>(value: &T, cache: &'static str) -> Response {
    match serde_json::to_vec(value) {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, cache),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// `GET /api/scene`.
pub(crate) async fn scene(State(app): State<AppState>) -> Response {
    let (layout, _) = app.store.layout();
    let mesh = {
        let hub = lock(&app.hub);
        scene_mesh(hub.session.scene(), &layout)
    };
    json(&mesh, "no-cache")
}

/// `GET /api/lighting`.
pub(crate) async fn lighting(State(app): State<AppState>) -> Response {
    json(&app.store.status(), "no-cache")
}

/// The query of a texture request.
#[derive(Debug, Deserialize)]
pub(crate) struct TextureQuery {
    format: Option<String>,
}

/// `GET /textures/{name}/{version}` (and `{version}.png`). Object names may hold `/`
/// (`Desk1/Top/Shape1`): the version is the last segment, the name everything before it,
/// percent-encoded or not.
pub(crate) async fn texture(
    State(app): State<AppState>,
    Path(path): Path<String>,
    Query(query): Query<TextureQuery>,
) -> Response {
    let Some((name, version)) = path.rsplit_once('/') else {
        return (StatusCode::NOT_FOUND, "/textures/{name}/{version}").into_response();
    };
    let (name, version) = (name.to_string(), version.to_string());
    let (number, png) = match version.strip_suffix(".png") {
        Some(v) => (v, true),
        None => (version.as_str(), false),
    };
    let Ok(number) = number.parse::<u64>() else {
        return (StatusCode::NOT_FOUND, "a texture version is a number").into_response();
    };
    let format = match query.format.as_deref() {
        None | Some("f32") => TextureFormat::RgbaF32,
        Some("f16") => TextureFormat::RgbaF16,
        Some(other) => {
            return (
                StatusCode::BAD_REQUEST,
                format!("unknown texture format `{other}` (f32 or f16)"),
            )
                .into_response()
        }
    };
    let Some(image) = app.store.get(&name, number) else {
        return (
            StatusCode::NOT_FOUND,
            format!("no texture `{name}` at version {number}"),
        )
            .into_response();
    };
    let (body, kind) = if png {
        (encode_png(&image), "image/png")
    } else {
        (encode_texture(&image, format), "application/octet-stream")
    };
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "public, max-age=31536000, immutable"),
        ],
        Body::from(body),
    )
        .into_response()
}

/// 404 for routes with nothing behind them (`/docs/…` without `--data`).
pub(crate) async fn not_found() -> Response {
    (StatusCode::NOT_FOUND, "no documentation here").into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_match_known_encodings() {
        for (x, h) in [
            (0.0f32, 0x0000u16),
            (-0.0, 0x8000),
            (1.0, 0x3c00),
            (-2.0, 0xc000),
            (65504.0, 0x7bff),
            (1e6, 0x7c00),
            (f32::INFINITY, 0x7c00),
            (0.5, 0x3800),
            (6.103_515_6e-5, 0x0400),
            (5.960_464_5e-8, 0x0001),
            (1.0e-9, 0x0000),
            (1.000_976_6, 0x3c01),
            (1.000_488_3, 0x3c00), // halfway: ties to even
        ] {
            assert_eq!(f16_bits(x), h, "{x}");
        }
        assert_eq!(f16_bits(f32::NAN) & 0x7c00, 0x7c00);
        assert_ne!(f16_bits(f32::NAN) & 0x3ff, 0);
    }

    /// The `half` crate encodes every value the hand-written `f16_bits` does, bit for bit:
    /// a sweep over the f32 bit patterns, and every exponent with the mantissa tails that
    /// decide rounding (ties to even, just below and above, carries into the exponent),
    /// which covers half subnormals, underflow to zero, overflow to infinity, ±0 and ±∞.
    /// NaN: the same quiet NaN for the canonical NaNs; for NaNs with a payload `half`
    /// keeps the payload's top bits where `f16_bits` dropped them (both are NaN).
    #[test]
    fn the_half_crate_encodes_as_f16_bits_did() {
        let half_bits = |x: f32| half::f16::from_f32(x).to_bits();
        let mut checked = 0u64;
        let mut check = |bits: u32| {
            let x = f32::from_bits(bits);
            if x.is_nan() {
                let h = half_bits(x);
                assert_eq!(h & 0x7c00, 0x7c00, "{bits:#010x}");
                assert_ne!(h & 0x3ff, 0, "{bits:#010x}");
                assert_eq!(h & 0x8000, f16_bits(x) & 0x8000, "{bits:#010x}");
            } else {
                assert_eq!(half_bits(x), f16_bits(x), "{x:e} ({bits:#010x})");
            }
            checked += 1;
        };
        for bits in (0..=u32::MAX).step_by(251) {
            check(bits);
        }
        let tails = [
            0u32, 1, 0x0fff, 0x1000, 0x1001, 0x1fff, 0x2000, 0x2fff, 0x3000, 0x3001,
        ];
        let heads = [0u32, 1, 2, 0x155, 0x200, 0x2aa, 0x3fe, 0x3ff];
        for sign in [0u32, 0x8000_0000] {
            for exp in 0u32..=255 {
                for head in heads {
                    for tail in tails {
                        check(sign | exp << 23 | head << 13 | tail);
                    }
                }
                // Half subnormals: the rounding point moves with the exponent.
                if (102..=113).contains(&exp) {
                    for man in (0..0x80_0000u32).step_by(97) {
                        check(sign | exp << 23 | man);
                    }
                    for shift in 0..24 {
                        let mid = 1u32 << shift;
                        for man in [mid - 1, mid, mid + 1, 3 * mid, mid | (mid << 1)] {
                            check(sign | exp << 23 | (man & 0x7f_ffff));
                        }
                    }
                }
            }
        }
        for x in [f32::NAN, -f32::NAN] {
            assert_eq!(half_bits(x), f16_bits(x), "{x}");
        }
        assert!(checked > 17_000_000, "{checked}");
    }

    #[test]
    fn crc32_of_iend_is_the_png_constant() {
        assert_eq!(crc32(b"IEND"), 0xae42_6082);
    }

    #[test]
    fn texture_encoding_has_header_and_rgba() {
        let image = Image {
            width: 2,
            height: 1,
            texels: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
        };
        let bytes = encode_texture(&image, TextureFormat::RgbaF32);
        assert_eq!(&bytes[..4], TEXTURE_MAGIC);
        assert_eq!(bytes.len(), 16 + 2 * 4 * 4);
        let f = |i: usize| f32::from_le_bytes(bytes[16 + 4 * i..20 + 4 * i].try_into().unwrap());
        assert_eq!(
            [f(0), f(1), f(2), f(3), f(4), f(7)],
            [1.0, 2.0, 3.0, 1.0, 4.0, 1.0]
        );
        let half = encode_texture(&image, TextureFormat::RgbaF16);
        assert_eq!(half.len(), 16 + 2 * 4 * 2);
        assert_eq!(u32::from_le_bytes(half[12..16].try_into().unwrap()), 2);
        let png = encode_png(&image);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}
