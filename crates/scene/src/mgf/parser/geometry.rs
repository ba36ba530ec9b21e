//! The geometry entities: faces `f`, faces with holes `fh`, and the primitives `sph`, `cyl`,
//! `cone`, `ring`, `torus` and `prism` tessellated into faces (as the MGF parser library
//! does, with `nqcdivs` segments per quarter circle).

use glam::DVec3;

use crate::error::Error;
use crate::mgf::description::{Face, Item};
use crate::mgf::faces::FaceVertex;
use crate::mgf::lexer::{Entity, Word};
use crate::mgf::primitives;

use super::{at, err, FileData, Parser, VertexCtx};

impl Parser<'_> {
    /// A face vertex: transformed, rounded to f32 like RenderPark's stored points.
    fn face_vertex(&mut self, file: &FileData, w: &Word) -> Result<FaceVertex, Error> {
        let v = self.vertex(file, w)?;
        let p = self.xform(v.p).as_vec3().as_dvec3();
        let id = if v.n != DVec3::ZERO { v.id } else { self.id() };
        Ok(FaceVertex { p, id })
    }

    /// Hands a face to the output with the current material and orientation.
    fn emit_face(&mut self, file: &FileData, w: &Word, vs: Vec<FaceVertex>, from_primitive: bool) {
        let face = Face {
            at: at(file, w),
            vertices: vs,
            from_primitive,
            reversed: self.rev(),
            material: self.current_mat().clone(),
            material_name: self.mat_cur.clone(),
        };
        self.out.item(Item::Face(face));
    }

    /// A face of a primitive, given in the local (untransformed) frame.
    fn emit_local(&mut self, file: &FileData, w: &Word, local: &[DVec3]) {
        let vs: Vec<FaceVertex> = local
            .iter()
            .map(|p| FaceVertex {
                p: self.xform(*p).as_vec3().as_dvec3(),
                id: 0,
            })
            .collect();
        let vs: Vec<FaceVertex> = vs
            .into_iter()
            .map(|mut v| {
                v.id = self.id();
                v
            })
            .collect();
        self.emit_face(file, w, vs, true);
    }

    /// `f v1 v2 v3 …`.
    pub(super) fn f_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        self.stats.faces += 1;
        let w = &e.words;
        let args = &w[1..];
        if args.len() < 3 {
            return Err(err(
                file,
                &w[0],
                "expected at least three vertex names after `f`",
            ));
        }
        let mut vs = Vec::with_capacity(args.len());
        for a in args {
            let v = self.face_vertex(file, a)?;
            vs.push(v);
        }
        self.emit_face(file, &w[0], vs, false);
        Ok(())
    }

    /// `fh v1 … - h1 … - …`: outer contour then holes, separated by `-`; holes are joined to
    /// the outer contour by seams at the nearest vertices, then read as an `f`.
    pub(super) fn fh_entity(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        self.stats.faces += 1;
        let w = &e.words;
        if w.len() > 10_001 {
            return Err(err(
                file,
                &w[0],
                "expected at most 10000 vertices in an `fh` face",
            ));
        }
        let mut contours: Vec<Vec<FaceVertex>> = vec![Vec::new()];
        for a in &w[1..] {
            if &*a.text == "-" {
                contours.push(Vec::new());
            } else if let Some(c) = contours.last_mut() {
                let v = self.face_vertex(file, a)?;
                c.push(v);
            }
        }
        contours.retain(|c| !c.is_empty());
        if contours.first().is_none_or(|c| c.len() < 3) {
            return Err(err(
                file,
                &w[0],
                "expected at least three vertex names in the outer contour of `fh`",
            ));
        }
        let outer = join_holes(contours);
        self.emit_face(file, &w[0], outer, false);
        Ok(())
    }

    /// `sph`, `cyl`, `cone`, `ring`, `torus`, `prism`: tessellated, each face emitted.
    pub(super) fn primitive(&mut self, file: &FileData, e: &Entity) -> Result<(), Error> {
        self.stats.primitives += 1;
        let w = &e.words;
        let faces = self.tessellate(file, e)?;
        for f in &faces {
            self.emit_local(file, &w[0], f);
        }
        Ok(())
    }

    /// A primitive's faces in its local frame.
    fn tessellate(&self, file: &FileData, e: &Entity) -> Result<Vec<Vec<DVec3>>, Error> {
        let w = &e.words;
        let args = &w[1..];
        let kw = e.keyword();
        let nq = self.nq;
        let mut faces: Vec<Vec<DVec3>> = Vec::new();
        let mut emit = |p: &[DVec3]| faces.push(p.to_vec());
        let fail = |i: usize, m: String| err(file, &w[i.min(w.len() - 1)], format!("`{kw}`: {m}"));
        let need_normal = |v: &VertexCtx, at: &Word| {
            if v.n == DVec3::ZERO {
                Err(err(
                    file,
                    at,
                    format!("expected a centre vertex with a normal (`n`) for `{kw}`"),
                ))
            } else {
                Ok(v.n)
            }
        };
        match kw {
            "sph" => {
                self.nargs(file, e, 2)?;
                let c = self.vertex(file, &args[0])?;
                let r = self.num(file, &args[1], "a radius")?;
                primitives::sphere(nq, c.p, r, &mut emit).map_err(|(i, m)| fail(i, m))?;
            }
            "cyl" => {
                self.nargs(file, e, 3)?;
                let a = self.vertex(file, &args[0])?;
                let r = self.num(file, &args[1], "a radius")?;
                let b = self.vertex(file, &args[2])?;
                primitives::cone(nq, a.p, r, b.p, r, &mut emit).map_err(|(i, m)| fail(i, m))?;
            }
            "cone" => {
                self.nargs(file, e, 4)?;
                let a = self.vertex(file, &args[0])?;
                let r1 = self.num(file, &args[1], "a radius")?;
                let b = self.vertex(file, &args[2])?;
                let r2 = self.num(file, &args[3], "a radius")?;
                primitives::cone(nq, a.p, r1, b.p, r2, &mut emit).map_err(|(i, m)| fail(i, m))?;
            }
            "ring" | "torus" => {
                self.nargs(file, e, 3)?;
                let c = self.vertex(file, &args[0])?;
                let n = need_normal(&c, &args[0])?;
                let r0 = self.num(file, &args[1], "an inner radius")?;
                let r1 = self.num(file, &args[2], "an outer radius")?;
                if kw == "ring" {
                    primitives::ring(nq, c.p, n, r0, r1, &mut emit).map_err(|(i, m)| fail(i, m))?;
                } else {
                    primitives::torus(nq, c.p, n, r0, r1, &mut emit)
                        .map_err(|(i, m)| fail(i, m))?;
                }
            }
            _ => {
                if args.len() < 4 {
                    return Err(err(
                        file,
                        &w[0],
                        "expected `prism v1 v2 v3 … length` (at least three vertices)",
                    ));
                }
                let (names, len) = args.split_at(args.len() - 1);
                let length = self.num(file, &len[0], "a prism length")?;
                let mut pts = Vec::with_capacity(names.len());
                for n in names {
                    pts.push(self.vertex(file, n)?.p);
                }
                primitives::prism(&pts, length, &mut |p: &[DVec3], _side| emit(p))
                    .map_err(|(i, m)| fail(i, m))?;
            }
        }
        Ok(faces)
    }
}

/// An outer contour (first) and its holes as one contour: each hole, nearest first, joined
/// to the contour built so far by a seam between their nearest vertices.
fn join_holes(mut contours: Vec<Vec<FaceVertex>>) -> Vec<FaceVertex> {
    let mut outer = contours.remove(0);
    while !contours.is_empty() {
        // The hole vertex nearest to the contour built so far.
        let mut best = (f64::INFINITY, 0, 0, 0);
        for (h, hole) in contours.iter().enumerate() {
            for (j, hv) in hole.iter().enumerate() {
                for (k, ov) in outer.iter().enumerate() {
                    let d = hv.p.distance_squared(ov.p);
                    if d < best.0 {
                        best = (d, h, j, k);
                    }
                }
            }
        }
        let (_, h, j, k) = best;
        let hole = contours.remove(h);
        let mut seam = Vec::with_capacity(hole.len() + 2);
        for t in 0..=hole.len() {
            seam.push(hole[(j + t) % hole.len()]);
        }
        seam.push(outer[k]);
        outer.splice(k + 1..k + 1, seam);
    }
    outer
}
