//! Fields that are not VRML97 but that real VRML97 files from other tools write on
//! built-in nodes: fields X3D (ISO/IEC 19775-1) added to the VRML97 node types, and
//! documented extensions of widely used browsers (Castle Game Engine, FreeWRL). A file
//! using one is read with an `extension-field` warning and the value skipped; any other
//! unknown field (a misspelling such as `apperance`) is still an error.

/// `(node type, field)` pairs; `"*"` matches every node type.
const EXTENSION_FIELDS: &[(&str, &str)] = &[
    // X3D: every node may carry metadata.
    ("*", "metadata"),
    // X3D: geometry `solid` on primitives and Text.
    ("Box", "solid"),
    ("Cone", "solid"),
    ("Cylinder", "solid"),
    ("Sphere", "solid"),
    ("Text", "solid"),
    ("LOD", "forceTransitions"),
    // X3D and Castle: appearance extensions.
    ("Appearance", "lineProperties"),
    ("Appearance", "fillProperties"),
    ("Appearance", "shaders"),
    ("Appearance", "blendMode"),
    ("Appearance", "normalMap"),
    ("Appearance", "heightMap"),
    ("Appearance", "heightMapScale"),
    ("Appearance", "effects"),
    ("Appearance", "alphaMode"),
    ("Appearance", "alphaChannel"),
    ("Appearance", "alphaCutoff"),
    ("Appearance", "backMaterial"),
    ("Appearance", "pointProperties"),
    ("Appearance", "receiveShadows"),
    ("Appearance", "shadowCaster"),
    // Castle: Shape extensions; X3D: Shape bounding box.
    ("Shape", "shading"),
    ("Shape", "bboxCenter"),
    ("Shape", "bboxSize"),
    ("Shape", "castShadow"),
    ("Shape", "render"),
    ("Shape", "collision"),
    // X3D / Castle: light extensions (scope and shadows).
    ("*Light", "global"),
    ("*Light", "shadows"),
    ("*Light", "shadowVolumes"),
    ("*Light", "shadowVolumesMain"),
    ("*Light", "kambiShadows"),
    ("*Light", "kambiShadowsMain"),
    ("*Light", "up"),
    ("*Light", "defaultShadowMap"),
    ("*Light", "projectionNear"),
    ("*Light", "projectionFar"),
    ("*Light", "projectionLocation"),
    ("*Light", "projectionRectangle"),
    ("*Light", "shadowIntensity"),
    ("*Light", "effects"),
    // X3D / Castle: texture extensions.
    ("*Texture", "textureProperties"),
    ("*Texture", "alphaChannel"),
    ("*Texture", "effects"),
    ("*Texture", "flipVertically"),
    // X3D / Castle: bindable node extensions.
    ("NavigationInfo", "transitionType"),
    ("NavigationInfo", "transitionTime"),
    ("NavigationInfo", "headlightNode"),
    ("NavigationInfo", "blendingSort"),
    ("NavigationInfo", "timeOriginAtLoad"),
    ("Viewpoint", "centerOfRotation"),
    ("Viewpoint", "retainUserOffsets"),
    ("Viewpoint", "gravityUp"),
    ("Background", "transparency"),
    ("Background", "shaders"),
    ("Background", "effects"),
    ("Fog", "volumetric"),
    ("Fog", "volumetricDirection"),
    ("Fog", "volumetricVisibilityStart"),
    // X3D / Castle: grouping node extensions.
    ("*", "render"),
    ("*", "visible"),
    ("*", "bboxDisplay"),
    ("Collision", "enabled"),
    ("Inline", "load"),
    // X3D: geometry extensions.
    ("*", "fogCoord"),
    ("*", "attrib"),
    ("*", "radianceTransfer"),
    // X3D 4 (written by Castle Game Engine and glTF converters): Material texture maps,
    // each with its texture-coordinate mapping name, and their scale factors.
    ("Material", "ambientTexture"),
    ("Material", "ambientTextureMapping"),
    ("Material", "diffuseTexture"),
    ("Material", "diffuseTextureMapping"),
    ("Material", "emissiveTexture"),
    ("Material", "emissiveTextureMapping"),
    ("Material", "normalTexture"),
    ("Material", "normalTextureMapping"),
    ("Material", "normalScale"),
    ("Material", "occlusionTexture"),
    ("Material", "occlusionTextureMapping"),
    ("Material", "occlusionStrength"),
    ("Material", "shininessTexture"),
    ("Material", "shininessTextureMapping"),
    ("Material", "specularTexture"),
    ("Material", "specularTextureMapping"),
    // Castle (from its VRML 1.0 heritage): physical material terms.
    ("Material", "mirror"),
    ("Material", "reflSpecular"),
    ("Material", "reflDiffuse"),
    ("Material", "transSpecular"),
    ("Material", "transDiffuse"),
    ("Material", "reflSpecularExp"),
    ("Material", "transSpecularExp"),
    // X3D: TimeSensor pause/resume.
    ("TimeSensor", "pauseTime"),
    ("TimeSensor", "resumeTime"),
    // X3D: a description on every sensor (pointing-device sensors since X3D 3.2, all
    // sensors since X3D 4), and the axis rotation of the drag sensors.
    ("*Sensor", "description"),
    ("PlaneSensor", "axisRotation"),
    ("CylinderSensor", "axisRotation"),
];

/// X3D renamed two VRML97 fields (ISO/IEC 19775-1 §10.4.4, §25.4.2): `Switch.choice` and
/// `LOD.level` are written `children`. Returns the VRML97 name for such an X3D name.
pub fn x3d_alias(node: &str, field: &str) -> Option<&'static str> {
    match (node, field) {
        ("Switch", "children") => Some("choice"),
        ("LOD", "children") => Some("level"),
        _ => None,
    }
}

/// The X3D spelling of VRML97 field `field` of `node`, if X3D renamed it.
pub fn x3d_name_of(node: &str, field: &str) -> Option<&'static str> {
    match (node, field) {
        ("Switch", "choice") | ("LOD", "level") => Some("children"),
        _ => None,
    }
}

/// True when `field` on node type `node` is a known X3D or browser extension field.
pub fn is_extension_field(node: &str, field: &str) -> bool {
    EXTENSION_FIELDS.iter().any(|(n, f)| {
        *f == field
            && (*n == "*"
                || *n == node
                || n.strip_prefix('*')
                    .is_some_and(|suffix| node.ends_with(suffix)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extension_fields() {
        assert!(is_extension_field("Box", "solid"));
        assert_eq!(x3d_alias("Switch", "children"), Some("choice"));
        assert_eq!(x3d_name_of("LOD", "level"), Some("children"));
        assert!(is_extension_field("SpotLight", "shadowVolumes"));
        assert!(is_extension_field("ImageTexture", "flipVertically"));
        assert!(is_extension_field("Group", "metadata"));
        assert!(!is_extension_field("Shape", "apperance"));
        assert!(!is_extension_field("Material", "solid"));
        assert!(is_extension_field("Material", "normalTexture"));
        assert!(is_extension_field("Appearance", "backMaterial"));
        assert!(!is_extension_field("Appearance", "normalTexture"));
        assert!(is_extension_field("TouchSensor", "description"));
        assert!(is_extension_field("ProximitySensor", "description"));
        assert!(!is_extension_field("Transform", "description"));
    }
}
