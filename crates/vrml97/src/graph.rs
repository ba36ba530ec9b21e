//! The expanded scene graph: built-in nodes only, every field present (defaults filled in),
//! PROTO instances replaced by their bodies with `IS` bindings substituted, `USE` resolved to
//! shared references (the same [`NodeRef`] appears wherever the node is used).
//!
//! This is what the `scene` crate consumes. It never sees PROTOs, `IS` or unresolved names.

use std::sync::Arc;

use crate::ast::FieldValue;
use crate::source::Origin;

/// A shared reference to an expanded node. `USE` of a DEF-named node yields a clone of the
/// same `Arc`, so `Arc::ptr_eq` tells instances of one node apart from copies.
pub type NodeRef = Arc<XNode>;

/// A field value in the expanded graph.
pub type XValue = FieldValue<NodeRef>;

/// One built-in node after expansion.
#[derive(Debug, PartialEq)]
pub struct XNode {
    /// The built-in node type (`Transform`, `Shape`, …), as spelled in the schema.
    pub type_name: String,
    /// The DEF name. For the node that renders a PROTO instance, the instance's DEF name.
    pub def: Option<String>,
    /// For nodes that come from a PROTO body: the PROTO type and the DEF name of the
    /// outermost instance they belong to, `Proto:Instance` (or `Proto` when the instance is
    /// unnamed). Names inside PROTO bodies live in their own namespace (§4.8.3), so the
    /// scene qualifies them with this scope.
    pub scope: Option<Arc<str>>,
    /// Every field of the node type, in schema order, with defaults filled in. Script nodes
    /// also list their interface fields. Events (eventIn/eventOut) are not listed.
    pub fields: Vec<XField>,
    /// Where the node was written.
    pub origin: Origin,
}

/// One field of an expanded node.
#[derive(Debug, PartialEq)]
pub struct XField {
    /// Field name.
    pub name: String,
    /// Its value.
    pub value: XValue,
    /// Where the value was written (the field assignment, or the PROTO default or the
    /// instance's field for `IS`); `None` when the schema default applies.
    pub origin: Option<Origin>,
}

impl XNode {
    /// The field named `name`.
    pub fn field(&self, name: &str) -> Option<&XField> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The value of field `name`.
    pub fn get(&self, name: &str) -> Option<&XValue> {
        self.field(name).map(|f| &f.value)
    }

    /// The SFNode child in field `name`, if any.
    pub fn sfnode(&self, name: &str) -> Option<&NodeRef> {
        match self.get(name) {
            Some(FieldValue::SFNode(Some(n))) => Some(n),
            _ => None,
        }
    }

    /// The MFNode children in field `name` (empty if absent).
    pub fn mfnode(&self, name: &str) -> &[NodeRef] {
        match self.get(name) {
            Some(FieldValue::MFNode(v)) => v,
            _ => &[],
        }
    }

    /// SFBool field, or `default` if absent or of another type.
    pub fn sfbool(&self, name: &str, default: bool) -> bool {
        match self.get(name) {
            Some(FieldValue::SFBool(b)) => *b,
            _ => default,
        }
    }

    /// SFFloat field, or `default`.
    pub fn sffloat(&self, name: &str, default: f32) -> f32 {
        match self.get(name) {
            Some(FieldValue::SFFloat(x)) => *x,
            _ => default,
        }
    }

    /// SFInt32 field, or `default`.
    pub fn sfint32(&self, name: &str, default: i32) -> i32 {
        match self.get(name) {
            Some(FieldValue::SFInt32(x)) => *x,
            _ => default,
        }
    }

    /// SFVec3f or SFColor field, or `default`.
    pub fn sfvec3f(&self, name: &str, default: [f32; 3]) -> [f32; 3] {
        match self.get(name) {
            Some(FieldValue::SFVec3f(v)) | Some(FieldValue::SFColor(v)) => *v,
            _ => default,
        }
    }

    /// SFVec2f field, or `default`.
    pub fn sfvec2f(&self, name: &str, default: [f32; 2]) -> [f32; 2] {
        match self.get(name) {
            Some(FieldValue::SFVec2f(v)) => *v,
            _ => default,
        }
    }

    /// SFRotation field, or `default`.
    pub fn sfrotation(&self, name: &str, default: [f32; 4]) -> [f32; 4] {
        match self.get(name) {
            Some(FieldValue::SFRotation(v)) => *v,
            _ => default,
        }
    }

    /// MFVec3f or MFColor field (empty if absent).
    pub fn mfvec3f(&self, name: &str) -> &[[f32; 3]] {
        match self.get(name) {
            Some(FieldValue::MFVec3f(v)) | Some(FieldValue::MFColor(v)) => v,
            _ => &[],
        }
    }

    /// MFVec2f field (empty if absent).
    pub fn mfvec2f(&self, name: &str) -> &[[f32; 2]] {
        match self.get(name) {
            Some(FieldValue::MFVec2f(v)) => v,
            _ => &[],
        }
    }

    /// MFInt32 field (empty if absent).
    pub fn mfint32(&self, name: &str) -> &[i32] {
        match self.get(name) {
            Some(FieldValue::MFInt32(v)) => v,
            _ => &[],
        }
    }

    /// MFFloat field (empty if absent).
    pub fn mffloat(&self, name: &str) -> &[f32] {
        match self.get(name) {
            Some(FieldValue::MFFloat(v)) => v,
            _ => &[],
        }
    }

    /// MFRotation field (empty if absent).
    pub fn mfrotation(&self, name: &str) -> &[[f32; 4]] {
        match self.get(name) {
            Some(FieldValue::MFRotation(v)) => v,
            _ => &[],
        }
    }

    /// MFString field (empty if absent).
    pub fn mfstring(&self, name: &str) -> &[String] {
        match self.get(name) {
            Some(FieldValue::MFString(v)) => v,
            _ => &[],
        }
    }

    /// Where field `name` was set, or else where the node was written.
    pub fn field_origin(&self, name: &str) -> Origin {
        self.field(name)
            .and_then(|f| f.origin)
            .unwrap_or(self.origin)
    }
}
