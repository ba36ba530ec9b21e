//! ROUTE statements, checked for existence, direction and type (§4.10), wherever they are
//! written: among statements, in node bodies, and (leniently) in node lists.

use super::scope::DefKind;
use super::{err, Parser};
use crate::ast::*;
use crate::lexer::Tok;
use crate::schema;
use crate::values::PResult;

impl Parser<'_, '_> {
    /// A ROUTE written inside an MFNode list, where VRML97 allows only nodes but many
    /// exporters write ROUTEs among the children. Checked like any ROUTE and, with a
    /// warning, kept as a ROUTE of the body of the node whose field the list is: a ROUTE is
    /// a statement of its scope wherever it is written, so that is what it means. A PROTO
    /// field default has no such node; a ROUTE there is dropped with the warning.
    pub(super) fn list_route(&mut self) -> PResult<()> {
        let Some(r) = self.route()? else {
            return Ok(());
        };
        if self.owned_values.last() == Some(&true) {
            let msg = "ROUTE inside a node list (VRML97 allows only nodes there); read as a ROUTE of the node that has the list";
            self.warn("route-in-list", msg.into(), r.span);
            self.list_routes.push(r);
        } else {
            let msg = "ROUTE inside the node list of a PROTO field default (VRML97 allows only nodes there); dropped";
            self.warn("route-in-list", msg.into(), r.span);
        }
        Ok(())
    }

    /// A ROUTE; `None` (with a warning) when it connects a skipped unknown node.
    pub(super) fn route(&mut self) -> PResult<Option<Route>> {
        let start = self.c.bump().span;
        let from_node = self.ident("a node name after ROUTE")?;
        self.c
            .expect(Tok::Period, "'.' between node and event names")?;
        let from_event = self.ident("an eventOut name")?;
        if !self.c.at_kw("TO") {
            return Err(self.c.expected("TO"));
        }
        self.c.bump();
        let to_node = self.ident("a node name after TO")?;
        self.c
            .expect(Tok::Period, "'.' between node and event names")?;
        let to_event = self.ident("an eventIn name")?;
        let route = Route {
            span: start.to(to_event.span),
            from_node,
            from_event,
            to_node,
            to_event,
        };
        let from = self.lookup_def(&route.from_node.name);
        let to = self.lookup_def(&route.to_node.name);
        if matches!(from, Some(DefKind::Skipped)) || matches!(to, Some(DefKind::Skipped)) {
            self.warn(
                "route-skipped",
                "ROUTE to or from a skipped unknown node dropped".into(),
                route.span,
            );
            return Ok(None);
        }
        self.check_route(&route)?;
        Ok(Some(route))
    }

    /// §4.10: both nodes DEFined, from an eventOut (or exposedField) to an eventIn (or
    /// exposedField), same type.
    pub(super) fn check_route(&self, r: &Route) -> PResult<()> {
        let lookup = |id: &Ident| {
            self.lookup_def(&id.name).ok_or_else(|| {
                err(
                    "undefined-node",
                    format!(
                        "ROUTE names `{}`, which is not DEFined in this scope",
                        id.name
                    ),
                    id.span,
                )
            })
        };
        let from = lookup(&r.from_node)?;
        let to = lookup(&r.to_node)?;
        // Besides the exact name (and the set_/_changed names of exposedFields), a ROUTE may
        // name an eventOut `x_changed` as `x` and an eventIn `set_x` as `x`, as browsers
        // accept; the direction and type rules still apply.
        let resolve =
            |k: &DefKind, name: &str, out: bool| -> Result<Option<(Access, FieldType)>, ()> {
                let m = k.member(name)?;
                let good = |m: Option<(Access, FieldType)>| {
                    m.filter(|(a, _)| {
                        if out {
                            schema::is_event_out(*a)
                        } else {
                            schema::is_event_in(*a)
                        }
                    })
                };
                if good(m).is_some() {
                    return Ok(m);
                }
                let alias = if out {
                    format!("{name}_changed")
                } else {
                    format!("set_{name}")
                };
                Ok(good(k.member(&alias)?).or(m))
            };
        let (Ok(f), Ok(t)) = (
            resolve(&from, &r.from_event.name, true),
            resolve(&to, &r.to_event.name, false),
        ) else {
            return Ok(()); // a skipped unknown node: nothing to check against
        };
        let Some((fa, ft)) = f else {
            return Err(err(
                "unknown-event",
                format!(
                    "`{}` has no eventOut `{}`",
                    r.from_node.name, r.from_event.name
                ),
                r.from_event.span,
            ));
        };
        if !schema::is_event_out(fa) {
            return Err(err(
                "route-direction",
                format!(
                    "expected an eventOut or exposedField to route from, found {} `{}`",
                    fa.keyword(),
                    r.from_event.name
                ),
                r.from_event.span,
            ));
        }
        let Some((ta, tt)) = t else {
            return Err(err(
                "unknown-event",
                format!("`{}` has no eventIn `{}`", r.to_node.name, r.to_event.name),
                r.to_event.span,
            ));
        };
        if !schema::is_event_in(ta) {
            return Err(err(
                "route-direction",
                format!(
                    "expected an eventIn or exposedField to route to, found {} `{}`",
                    ta.keyword(),
                    r.to_event.name
                ),
                r.to_event.span,
            ));
        }
        if ft != tt {
            return Err(err(
                "route-type",
                format!(
                    "ROUTE from {} `{}` to {} `{}`: the types must be equal",
                    ft.name(),
                    r.from_event.name,
                    tt.name(),
                    r.to_event.name
                ),
                r.span,
            ));
        }
        Ok(())
    }
}
