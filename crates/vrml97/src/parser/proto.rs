//! Declarations: PROTO and EXTERNPROTO interfaces and bodies (§4.8, §4.9), Script
//! interface declarations (§6.40), and the `IS` bindings checked against the enclosing
//! PROTO's interface (the access table of §4.8.3).

use std::collections::HashMap;
use std::rc::Rc;

use super::scope::{Iface, ProtoInfo};
use super::{builtin_urn, err, Parser};
use crate::ast::*;
use crate::lexer::Tok;
use crate::source::Span;
use crate::values::{PResult, SyntaxError};

impl Parser<'_, '_> {
    /// §4.8.3: a node member may be bound with IS to an interface member of the enclosing
    /// PROTO when the types are equal and the access types are compatible.
    pub(super) fn check_is(
        &mut self,
        node_access: Access,
        ftype: FieldType,
        target: &Ident,
    ) -> PResult<()> {
        let Some(Some(iface)) = self.iface.last() else {
            return Err(err(
                "is-outside-proto",
                "IS is only allowed inside a PROTO body",
                target.span,
            ));
        };
        let Some((pa, pt, _)) = iface.iter().find(|(_, _, n)| *n == target.name) else {
            return Err(err(
                "unknown-is",
                format!(
                    "the enclosing PROTO declares no field or event named `{}`",
                    target.name
                ),
                target.span,
            ));
        };
        if *pt != ftype {
            return Err(err(
                "is-type-mismatch",
                format!(
                    "IS `{}`: expected an interface member of type {}, found {}",
                    target.name,
                    ftype.name(),
                    pt.name()
                ),
                target.span,
            ));
        }
        let ok = match node_access {
            Access::ExposedField => true,
            a => a == *pa,
        };
        if !ok && node_access == Access::Field && *pa == Access::ExposedField {
            // §4.8.3 forbids this, but it is common and harmless in a static world: the field
            // takes the value; only later events to the exposedField would be lost.
            let msg = format!(
                "IS `{}`: a node field bound to an interface exposedField (§4.8.3 allows only a field); events to it will not reach the node",
                target.name
            );
            self.warn("is-access-lenient", msg, target.span);
            return Ok(());
        }
        if !ok {
            return Err(err(
                "is-access-mismatch",
                format!(
                    "IS `{}`: a node {} cannot be bound to an interface {}",
                    target.name,
                    node_access.keyword(),
                    pa.keyword()
                ),
                target.span,
            ));
        }
        Ok(())
    }

    pub(super) fn access_and_type(&mut self) -> PResult<(Access, FieldType, Span)> {
        let start = self.c.tok.span;
        let Some(access) =
            Access::from_keyword(self.c.cur()).filter(|_| self.c.tok.kind == Tok::Ident)
        else {
            return Err(self.c.expected("field, exposedField, eventIn or eventOut"));
        };
        self.c.bump();
        let Some(ty) = FieldType::from_name(self.c.cur()).filter(|_| self.c.tok.kind == Tok::Ident)
        else {
            return Err(self.c.expected("a field type (SFBool … MFVec3f)"));
        };
        self.c.bump();
        Ok((access, ty, start))
    }

    /// A default value in a PROTO interface: own DEF namespace, no IS (§4.8.3).
    pub(super) fn default_value(
        &mut self,
        ty: FieldType,
        name: &str,
    ) -> PResult<FieldValue<NodeStatement>> {
        self.defs.push(HashMap::new());
        self.see_outer.push(true);
        self.iface.push(None);
        self.owned_values.push(false);
        let v = self.value(ty, None, &format!("the default of `{name}`"));
        self.owned_values.pop();
        self.iface.pop();
        self.see_outer.pop();
        self.defs.pop();
        v
    }

    pub(super) fn interface(&mut self, with_values: bool) -> PResult<Vec<InterfaceDecl>> {
        let is_extern = !with_values;
        self.c.expect(Tok::LBracket, "'[' to open the interface")?;
        let mut out: Vec<InterfaceDecl> = Vec::new();
        while self.c.tok.kind != Tok::RBracket {
            let (access, field_type, start) = self.access_and_type()?;
            let name = self.ident("a field or event name")?;
            let value = if with_values && matches!(access, Access::Field | Access::ExposedField) {
                Some(FieldRhs::Value(self.default_value(field_type, &name.name)?))
            } else {
                let k = self.c.tok.kind;
                let next_is_decl = (k == Tok::Ident
                    && Access::from_keyword(self.c.cur()).is_some())
                    || k == Tok::RBracket;
                if !next_is_decl {
                    let what = if with_values {
                        format!(
                            "`{}` is an {}: it takes no value",
                            name.name,
                            access.keyword()
                        )
                    } else {
                        format!(
                            "EXTERNPROTO declarations take no values (after `{}`)",
                            name.name
                        )
                    };
                    return Err(err("value-for-event", what, self.c.tok.span));
                }
                None
            };
            if let Err(e) = self.check_decl_conflict(&out, access, &name) {
                if !is_extern {
                    return Err(e);
                }
                // EXTERNPROTOs written for several browsers sometimes list one name with two
                // types; the first declaration is used.
                self.warn(
                    e.code,
                    format!("{}; the first declaration is used", e.message),
                    e.span,
                );
            }
            let span = start.to(name.span);
            out.push(InterfaceDecl {
                access,
                field_type,
                name,
                value,
                span,
            });
        }
        self.c.bump();
        Ok(out)
    }

    /// Names in one interface must be distinct, counting the implicit `set_x`/`x_changed`
    /// of exposedFields (§4.7, §4.8.2).
    pub(super) fn check_decl_conflict(
        &self,
        prev: &[InterfaceDecl],
        access: Access,
        name: &Ident,
    ) -> PResult<()> {
        let aliases = |a: Access, n: &str| -> Vec<String> {
            if a == Access::ExposedField {
                vec![n.to_string(), format!("set_{n}"), format!("{n}_changed")]
            } else {
                vec![n.to_string()]
            }
        };
        let mine = aliases(access, &name.name);
        for d in prev {
            let theirs = aliases(d.access, &d.name.name);
            if let Some(clash) = mine.iter().find(|m| theirs.contains(m)) {
                return Err(SyntaxError {
                    code: "interface-conflict",
                    message: format!(
                        "`{}` conflicts with the earlier {} `{}` (both define `{clash}`)",
                        name.name,
                        d.access.keyword(),
                        d.name.name
                    ),
                    span: name.span,
                });
            }
        }
        Ok(())
    }

    pub(super) fn proto(&mut self) -> PResult<ProtoDecl> {
        let start = self.c.bump().span;
        let name = self.ident("a PROTO name")?;
        self.enter(name.span)?;
        self.defining.push(name.name.clone());
        let interface = self.interface(true);
        let interface = match interface {
            Ok(i) => i,
            Err(e) => {
                self.defining.pop();
                return Err(e);
            }
        };
        let iface: Iface = Rc::new(
            interface
                .iter()
                .map(|d| (d.access, d.field_type, d.name.name.clone()))
                .collect(),
        );
        self.c.expect(Tok::LBrace, "'{' to open the PROTO body")?;
        self.protos.push(HashMap::new());
        self.defs.push(HashMap::new());
        self.see_outer.push(false);
        self.iface.push(Some(iface.clone()));
        let body = self.statements(false);
        self.defining.pop();
        let eff = body.as_ref().ok().and_then(|body| {
            body.iter().find_map(|s| match s {
                Statement::Node(NodeStatement::Node(n)) => {
                    Some(self.eff_of_type(&n.type_name.name))
                }
                Statement::Node(NodeStatement::Use(u)) => {
                    Some(self.lookup_def(&u.name).and_then(|k| k.eff()))
                }
                _ => None,
            })
        });
        let eff = eff.flatten();
        self.iface.pop();
        self.see_outer.pop();
        self.defs.pop();
        self.protos.pop();
        let body = body?;
        let close = self.c.expect(Tok::RBrace, "'}' to close the PROTO body")?;
        self.depth -= 1;
        let info = Rc::new(ProtoInfo { iface, eff });
        if let Some(scope) = self.protos.last_mut() {
            scope.insert(name.name.clone(), info);
        }
        Ok(ProtoDecl {
            name,
            interface,
            body,
            span: start.to(close.span),
        })
    }

    pub(super) fn externproto(&mut self) -> PResult<ExternProtoDecl> {
        let start = self.c.bump().span;
        let name = self.ident("an EXTERNPROTO name")?;
        let interface = self.interface(false)?;
        let url_start = self.c.tok.span;
        let urls = match self
            .c
            .plain_value::<NodeStatement>(FieldType::MFString, self.opts.limits.max_values)
        {
            Ok(FieldValue::MFString(v)) => v,
            Ok(_) => Vec::new(),
            Err(_) => return Err(self.c.expected("the EXTERNPROTO URL list (strings)")),
        };
        let end = Span::new(url_start.start as usize, self.c.tok.span.start as usize);
        let iface: Iface = Rc::new(
            interface
                .iter()
                .map(|d| (d.access, d.field_type, d.name.name.clone()))
                .collect(),
        );
        let eff = urls.iter().find_map(|u| builtin_urn(u));
        if let Some(scope) = self.protos.last_mut() {
            scope.insert(name.name.clone(), Rc::new(ProtoInfo { iface, eff }));
        }
        Ok(ExternProtoDecl {
            name,
            interface,
            urls,
            span: start.to(end),
        })
    }

    /// A Script interface declaration (§6.40): `eventIn T n`, `eventOut T n`, `field T n v`,
    /// each optionally `IS x` inside a PROTO body. exposedField is not allowed in VRML97.
    pub(super) fn script_decl(&mut self, access: Access) -> PResult<InterfaceDecl> {
        let (access, field_type, start) = {
            if access == Access::ExposedField {
                return Err(err(
                    "exposedfield-in-script",
                    "exposedField is not allowed in a VRML97 Script interface (use field, eventIn or eventOut)",
                    self.c.tok.span,
                ));
            }
            self.access_and_type()?
        };
        let name = self.ident("a field or event name")?;
        let value = if self.c.at_kw("IS") {
            self.c.bump();
            let target = self.ident("an interface name after IS")?;
            self.check_is(access, field_type, &target)?;
            Some(FieldRhs::Is(target))
        } else if access == Access::Field {
            Some(FieldRhs::Value(self.value(
                field_type,
                None,
                &format!("Script field `{}`", name.name),
            )?))
        } else {
            None
        };
        Ok(InterfaceDecl {
            access,
            field_type,
            span: start.to(name.span),
            name,
            value,
        })
    }
}
