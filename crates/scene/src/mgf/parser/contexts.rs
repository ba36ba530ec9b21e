//! The colour (`c`, `cxy`, `cspec`, `cct`, `cmix`), material (`m`, `sides`, `rd`, `td`,
//! `ed`, `rs`, `ts`, `ir`) and vertex (`v`, `p`, `n`) contexts.

use std::rc::Rc;

use glam::DVec3;

use crate::error::Error;
use crate::mgf::color::Color;
use crate::mgf::description::MgfMaterial;
use crate::mgf::faces;
use crate::mgf::lexer::{Entity, Word};

use super::{err, FileData, Parser, VertexCtx};

/// `c`, `m` or `v` arguments: `[id [= [template]]]`.
struct ContextArgs<'a> {
    /// The context's name; `None` for the unnamed context.
    name: Option<&'a Word>,
    /// `=` was given: a definition (otherwise the named context is re-established).
    define: bool,
    /// The template a definition copies.
    template: Option<&'a Word>,
}

fn undefined(file: &FileData, w: &Word, what: &str) -> Error {
    err(
        file,
        w,
        format!("expected a defined {what} name, `{}` is undefined", w.text),
    )
}

impl Parser<'_> {
    fn context_args<'a>(&self, file: &FileData, e: &'a Entity) -> Result<ContextArgs<'a>, Error> {
        let a = &e.words[1..];
        let args = |name, define, template| ContextArgs {
            name,
            define,
            template,
        };
        match a.len() {
            0 => Ok(args(None, false, None)),
            1 => Ok(args(Some(&a[0]), false, None)),
            2 | 3 if &*a[1].text == "=" => Ok(args(Some(&a[0]), true, a.get(2))),
            2 | 3 => Err(err(
                file,
                &a[1],
                format!("expected `=` after the name in `{}`", e.keyword()),
            )),
            _ => Err(err(
                file,
                &a[3],
                format!("expected `{} [id [= [template]]]`", e.keyword()),
            )),
        }
    }

    // ---- colours -------------------------------------------------------------------

    pub(super) fn c_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let c = self.context_args(file, e)?;
        let Some(name) = c.name else {
            self.color_cur = None;
            self.color_unnamed = Color::default();
            return Ok(());
        };
        if c.define {
            let c = match c.template {
                Some(t) => *self
                    .colors
                    .get(&*t.text)
                    .ok_or_else(|| undefined(file, t, "colour"))?,
                None => Color::default(),
            };
            self.colors.insert(name.text.to_string(), c);
        } else if !self.colors.contains_key(&*name.text) {
            return Err(undefined(file, name, "colour"));
        }
        self.color_cur = Some(name.text.to_string());
        Ok(())
    }

    /// `cxy`, `cspec`, `cct` and `cmix`: set the current colour.
    pub(super) fn colour_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let w = &e.words;
        let args = &w[1..];
        let c = match e.keyword() {
            "cxy" => {
                self.nargs(file, e, 2)?;
                let x = self.num(file, &args[0], "the CIE x chromaticity")?;
                let y = self.num(file, &args[1], "the CIE y chromaticity")?;
                Color::from_xy(x, y).map_err(|m| err(file, &args[0], format!("expected {m}")))?
            }
            "cspec" => {
                if args.len() < 4 {
                    return Err(err(
                        file,
                        &w[0],
                        "expected `cspec l_min l_max` and at least two samples",
                    ));
                }
                let lo = self.num(file, &args[0], "the minimum wavelength in nm")?;
                let hi = self.num(file, &args[1], "the maximum wavelength in nm")?;
                let mut s = Vec::with_capacity(args.len() - 2);
                for a in &args[2..] {
                    let v = self.num(file, a, "a spectral sample")?;
                    s.push(v);
                }
                Color::from_spectrum(lo, hi, &s)
                    .map_err(|m| err(file, &args[0], format!("expected {m}")))?
            }
            "cct" => {
                self.nargs(file, e, 1)?;
                let t = self.num(file, &args[0], "a colour temperature in kelvin")?;
                Color::from_temperature(t)
                    .map_err(|m| err(file, &args[0], format!("expected {m}")))?
            }
            _ => self.cmix(file, e)?,
        };
        self.set_color(c);
        Ok(())
    }

    /// `cmix w1 c1 w2 c2 …`: a photometric mixture of defined colours.
    fn cmix(&self, file: &FileData, e: &Entity) -> Result<Color, Error> {
        let w = &e.words;
        let args = &w[1..];
        if args.len() < 2 || args.len() % 2 == 1 {
            return Err(err(
                file,
                &w[0],
                "expected `cmix w1 c1 w2 c2 …` (weight, colour name pairs)",
            ));
        }
        let mut parts = Vec::new();
        for pair in args.chunks(2) {
            let wt = self.num(file, &pair[0], "a colour weight")?;
            let c = *self
                .colors
                .get(&*pair[1].text)
                .ok_or_else(|| undefined(file, &pair[1], "colour"))?;
            parts.push((wt, c));
        }
        Color::mix(&parts).map_err(|m| err(file, &w[0], format!("expected {m}")))
    }

    fn color(&self) -> Color {
        match &self.color_cur {
            Some(n) => self.colors.get(n.as_str()).copied().unwrap_or_default(),
            None => self.color_unnamed,
        }
    }

    fn set_color(&mut self, c: Color) {
        match &self.color_cur {
            Some(n) => {
                if let Some(slot) = self.colors.get_mut(n.as_str()) {
                    *slot = c;
                }
            }
            None => self.color_unnamed = c,
        }
    }

    // ---- materials -----------------------------------------------------------------

    pub(super) fn m_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let c = self.context_args(file, e)?;
        let Some(name) = c.name else {
            self.mat_cur = None;
            self.mat_unnamed = MgfMaterial::new(self.id());
            return Ok(());
        };
        if c.define {
            let version = self.id();
            let mut m = match c.template {
                Some(t) => self
                    .mats
                    .get(&*t.text)
                    .cloned()
                    .ok_or_else(|| undefined(file, t, "material"))?,
                None => MgfMaterial::new(version),
            };
            m.version = version;
            self.mats.insert(name.text.to_string(), m);
        } else if !self.mats.contains_key(&*name.text) {
            return Err(undefined(file, name, "material"));
        }
        self.mat_cur = Some(Rc::from(&*name.text));
        Ok(())
    }

    /// The current material.
    pub(super) fn current_mat(&self) -> &MgfMaterial {
        match &self.mat_cur {
            Some(n) => self.mats.get(&**n).unwrap_or(&self.mat_unnamed),
            None => &self.mat_unnamed,
        }
    }

    /// The current material, for a change (bumps its version).
    fn mat_mut(&mut self) -> &mut MgfMaterial {
        let version = self.id();
        let m = match &self.mat_cur {
            Some(n) if self.mats.contains_key(&**n) => self.mats.get_mut(&**n),
            _ => None,
        };
        let m = match m {
            Some(m) => m,
            None => &mut self.mat_unnamed,
        };
        m.version = version;
        m
    }

    /// `sides`, `rd`, `td`, `ed`, `rs`, `ts` and `ir`: change the current material.
    pub(super) fn material_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let args = &e.words[1..];
        match e.keyword() {
            "sides" => {
                self.nargs(file, e, 1)?;
                let s = match &*args[0].text {
                    "1" => 1,
                    "2" => 2,
                    other => {
                        return Err(err(
                            file,
                            &args[0],
                            format!("expected 1 or 2 after `sides`, found `{other}`"),
                        ))
                    }
                };
                self.mat_mut().sides = s;
            }
            "rd" | "td" | "ed" => self.diffuse(file, e)?,
            "rs" | "ts" => self.specular(file, e)?,
            _ => {
                self.nargs(file, e, 2)?;
                self.num(file, &args[0], "the real part of the index of refraction")?;
                self.num(
                    file,
                    &args[1],
                    "the imaginary part of the index of refraction",
                )?;
                // Not used by radiosity; a change still makes a new material version.
                self.mat_mut();
            }
        }
        Ok(())
    }

    /// `rd`, `td`, `ed`: a diffuse coefficient with the current colour.
    fn diffuse(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let args = &e.words[1..];
        self.nargs(file, e, 1)?;
        let what = match e.keyword() {
            "rd" => "a diffuse reflectance in [0, 1]",
            "td" => "a diffuse transmittance in [0, 1]",
            _ => "a non-negative diffuse emittance in lm/m²",
        };
        let v = self.num(file, &args[0], what)?;
        let bad = if e.keyword() == "ed" {
            v < 0.0
        } else {
            !(0.0..=1.0).contains(&v)
        };
        if bad {
            return Err(err(file, &args[0], format!("expected {what}, found {v}")));
        }
        let c = self.color();
        let m = self.mat_mut();
        match e.keyword() {
            "rd" => (m.rd, m.rd_c) = (v, c),
            "td" => (m.td, m.td_c) = (v, c),
            _ => (m.ed, m.ed_c) = (v, c),
        }
        Ok(())
    }

    /// `rs`, `ts`: a specular coefficient and roughness with the current colour.
    fn specular(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let args = &e.words[1..];
        self.nargs(file, e, 2)?;
        let v = self.num(file, &args[0], "a specular coefficient in [0, 1]")?;
        if !(0.0..=1.0).contains(&v) {
            return Err(err(
                file,
                &args[0],
                format!("expected a specular coefficient in [0, 1], found {v}"),
            ));
        }
        let a = self.num(file, &args[1], "a non-negative roughness")?;
        if a < 0.0 {
            return Err(err(
                file,
                &args[1],
                format!("expected a non-negative roughness, found {a}"),
            ));
        }
        let c = self.color();
        let m = self.mat_mut();
        if e.keyword() == "rs" {
            (m.rs, m.rs_a, m.rs_c) = (v, a, c);
        } else {
            (m.ts, m.ts_a, m.ts_c) = (v, a, c);
        }
        Ok(())
    }

    // ---- vertices ------------------------------------------------------------------

    pub(super) fn v_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let c = self.context_args(file, e)?;
        let Some(name) = c.name else {
            self.vert_cur = None;
            self.vert_unnamed = VertexCtx {
                id: self.id(),
                ..VertexCtx::ZERO
            };
            return Ok(());
        };
        if c.define {
            let mut v = match c.template {
                Some(t) => *self
                    .verts
                    .get(&*t.text)
                    .ok_or_else(|| undefined(file, t, "vertex"))?,
                None => VertexCtx::ZERO,
            };
            v.id = self.id();
            self.verts.insert(name.text.to_string(), v);
        } else if !self.verts.contains_key(&*name.text) {
            return Err(undefined(file, name, "vertex"));
        }
        self.vert_cur = Some(name.text.to_string());
        Ok(())
    }

    /// `p x y z` and `n dx dy dz`: the current vertex's point or normal.
    pub(super) fn point_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        let args = &e.words[1..];
        self.nargs(file, e, 3)?;
        let is_p = e.keyword() == "p";
        let what = if is_p {
            "a point coordinate"
        } else {
            "a normal component"
        };
        let x = self.num(file, &args[0], what)?;
        let y = self.num(file, &args[1], what)?;
        let z = self.num(file, &args[2], what)?;
        let v = DVec3::new(x, y, z);
        let id = self.id();
        let cur = match &self.vert_cur {
            Some(name) => self.verts.get_mut(name.as_str()),
            None => Some(&mut self.vert_unnamed),
        };
        if let Some(cur) = cur {
            if is_p {
                cur.p = v;
            } else {
                let l = v.length();
                cur.n = if l > faces::EPS { v / l } else { DVec3::ZERO };
            }
            cur.id = id;
        }
        Ok(())
    }

    /// A named vertex.
    pub(super) fn vertex(&self, file: &FileData, w: &Word) -> Result<VertexCtx, Error> {
        self.verts
            .get(&*w.text)
            .copied()
            .ok_or_else(|| undefined(file, w, "vertex"))
    }
}
