//! What names refer to while parsing: the PROTOs and DEF names in scope, the node type a
//! name resolves to, and the node-class check of a node put in a field (§4.6.2, §4.6.5,
//! §4.8.1).

use std::rc::Rc;

use super::{err, Parser};
use crate::ast::{Access, FieldType};
use crate::schema::{self, NodeClass, NodeSchema};
use crate::source::Span;
use crate::values::PResult;

/// A PROTO's (or Script's) interface: access, type and name of each member.
pub(super) type Iface = Rc<Vec<(Access, FieldType, String)>>;

/// What the parser knows about a PROTO or EXTERNPROTO in scope.
#[derive(Debug)]
pub(super) struct ProtoInfo {
    pub(super) iface: Iface,
    /// The built-in type of the first body node (what an instance is), when known.
    pub(super) eff: Option<&'static NodeSchema>,
}

/// What a DEF name refers to, for USE class checks and ROUTE typing.
#[derive(Clone, Debug)]
pub(super) enum DefKind {
    Builtin(&'static NodeSchema),
    Script(Iface),
    Proto(Rc<ProtoInfo>),
    /// An unknown node type that was skipped.
    Skipped,
}

impl DefKind {
    pub(super) fn eff(&self) -> Option<&'static NodeSchema> {
        match self {
            DefKind::Builtin(s) => Some(s),
            DefKind::Script(_) => schema::node("Script"),
            DefKind::Proto(p) => p.eff,
            DefKind::Skipped => None,
        }
    }

    /// `Ok(None)`: no such member; `Err(())`: unknown (skipped node), no check possible.
    pub(super) fn member(&self, name: &str) -> Result<Option<(Access, FieldType)>, ()> {
        match self {
            DefKind::Builtin(s) => Ok(s.member(name)),
            DefKind::Script(iface) => {
                let builtin = schema::node("Script").and_then(|s| s.member(name));
                Ok(builtin.or_else(|| {
                    schema::member_of(iface.iter().map(|(a, t, n)| (*a, *t, n.as_str())), name)
                }))
            }
            DefKind::Proto(p) => Ok(schema::member_of(
                p.iface.iter().map(|(a, t, n)| (*a, *t, n.as_str())),
                name,
            )),
            DefKind::Skipped => Err(()),
        }
    }
}

pub(super) enum NType {
    Builtin(&'static NodeSchema),
    Proto(Rc<ProtoInfo>),
}

impl Parser<'_, '_> {
    /// The DEF named `name` visible here (§4.6.2: the latest DEF before this point).
    pub(super) fn lookup_def(&self, name: &str) -> Option<DefKind> {
        for (i, d) in self.defs.iter().enumerate().rev() {
            if let Some(k) = d.get(name) {
                return Some(k.clone());
            }
            if !self.see_outer.get(i).copied().unwrap_or(false) {
                break;
            }
        }
        None
    }

    pub(super) fn resolve_type(&self, name: &str) -> Option<NType> {
        for scope in self.protos.iter().rev() {
            if let Some(p) = scope.get(name) {
                return Some(NType::Proto(p.clone()));
            }
        }
        schema::node(name).map(NType::Builtin)
    }

    pub(super) fn check_class(
        &self,
        eff: Option<&'static NodeSchema>,
        required: Option<NodeClass>,
        context: &str,
        span: Span,
    ) -> PResult<()> {
        if let (Some(eff), Some(class)) = (eff, required) {
            if !eff.fits(class) {
                return Err(err(
                    "wrong-node-class",
                    format!(
                        "expected {} in {context}, found a {} node",
                        class.describe(),
                        eff.name
                    ),
                    span,
                ));
            }
        }
        Ok(())
    }

    pub(super) fn eff_of_type(&self, name: &str) -> Option<&'static NodeSchema> {
        match self.resolve_type(name) {
            Some(NType::Builtin(s)) => Some(s),
            Some(NType::Proto(p)) => p.eff,
            None => None,
        }
    }
}
