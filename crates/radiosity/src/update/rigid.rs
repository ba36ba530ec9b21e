//! Rigid motions, and what may have changed a link's rays after a move (the predicates
//! of the link scans: step 3 and 4 of the module docs of `update`).

use crate::bvh::Bvh;
use crate::geometry::{Aabb, Polygon};
use crate::link::Node;
use crate::moved_boxes::{MovedBoxes, RigidMove};
use crate::shaft::{extent_meets_any, Shaft};
use crate::solver::Solver;

/// A rigid motion `x ↦ R x + t` (rotation and translation) that carries every moved
/// vertex to its new place: the moved object keeps its shape, so the form factors
/// between two of its elements do not change.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rigid {
    /// The rotation `R`.
    pub(crate) r: glam::Mat3,
    /// The translation `t`.
    pub(crate) t: glam::Vec3,
}

impl Rigid {
    /// The motion carrying each old vertex list onto the new one, if one rigid motion
    /// does within round-off (1e-4 of the object's size): found from three vertices far
    /// apart (an orthonormal frame before and after), then checked on every vertex.
    pub(crate) fn of<'a>(
        pairs: impl Iterator<Item = (&'a [glam::Vec3], &'a [glam::Vec3])> + Clone,
    ) -> Option<Rigid> {
        use glam::{Mat3, Vec3};
        let points = || {
            pairs
                .clone()
                .flat_map(|(a, b)| a.iter().copied().zip(b.iter().copied()))
        };
        let (p0, q0) = points().next()?;
        let (p1, q1) = points().max_by(|x, y| {
            (x.0 - p0)
                .length_squared()
                .total_cmp(&(y.0 - p0).length_squared())
        })?;
        let e1 = (p1 - p0).normalize_or_zero();
        let off = |p: Vec3| (p - p0) - e1 * e1.dot(p - p0);
        let (p2, q2) = points().max_by(|x, y| {
            off(x.0)
                .length_squared()
                .total_cmp(&off(y.0).length_squared())
        })?;
        let size = (p1 - p0).length();
        if size <= 0.0 || off(p2).length() <= 1e-3 * size {
            return None;
        }
        let frame = |a: Vec3, b: Vec3, c: Vec3| {
            let u = (b - a).normalize();
            let w = (c - a) - u * u.dot(c - a);
            let v = w.normalize();
            Mat3::from_cols(u, v, u.cross(v))
        };
        let r = frame(q0, q1, q2) * frame(p0, p1, p2).transpose();
        let t = q0 - r * p0;
        let tol = 1e-4 * size + 16.0 * f32::EPSILON * (p0.abs().max_element() + t.length());
        points()
            .all(|(p, q)| (r * p + t - q).length() <= tol)
            .then_some(Rigid { r, t })
    }

    /// Does it turn (not a translation)?
    pub(crate) fn turns(&self) -> bool {
        (self.r - glam::Mat3::IDENTITY)
            .to_cols_array()
            .iter()
            .any(|x| x.abs() > 1e-6)
    }

    /// The polygon `p` carried by the motion.
    pub(crate) fn carry_polygon(&self, p: &Polygon) -> Polygon {
        let mut v = [glam::Vec3::ZERO; 4];
        for (w, x) in v.iter_mut().zip(p.verts()) {
            *w = self.r * *x + self.t;
        }
        Polygon::new(&v[..p.verts().len()])
    }
}

impl RigidMove {
    /// Can a ray of the link `r ← s` (ends with boxes `rb`, `sb`), both ends moved with
    /// the object, have changed? `near` is the hierarchy of [`RigidMove::near`]: only a
    /// near polygon entering the hull of the link's rays can (a desk's top is near every
    /// link of the lamp standing on it, and in the hull of the few between its base and
    /// its top) — one whose box meets the box of the two ends, first (most of a chair's
    /// own links are far from the floor it stands on: no hull to build).
    pub(crate) fn meets(
        &self,
        solver: &Solver,
        near: &Bvh,
        r: Node,
        s: Node,
        rb: &Aabb,
        sb: &Aabb,
    ) -> bool {
        if solver.samples_may_change(r, &self.recovered)
            || solver.samples_may_change(s, &self.recovered)
        {
            return true;
        }
        if !near.any_overlapping(&rb.union(sb), 0.0) {
            return false;
        }
        match solver.ray_hull(r, s) {
            Some(hull) => near.meets_hull(&hull, [u32::MAX; 2]),
            None => true,
        }
    }
}

impl MovedBoxes {
    /// Can a moved polygon change a shadow ray of the link `r ← s` (ends with boxes
    /// `rb`, `sb`; `changed` from [`MovedBoxes::changed_flags`]; `moved` from
    /// [`MovedBoxes::polygon_bvh`])? First the shaft of the two boxes against the moved
    /// boxes, then against the moved polygons' boxes (through `moved`: a chair's box is
    /// mostly air); then, for ends whose own rays cannot change otherwise (no changed side
    /// among an element's or a cluster's representative surfaces), the convex hull that
    /// holds every ray of the link ([`Solver::ray_hull`]) against the moved polygons'
    /// hierarchy: a moved polygon changes a ray only by entering that hull. Ends whose
    /// own rays may change are re-evaluated when the shaft meets a moved polygon's box.
    /// (A chair's box meets the box shaft of 13k links of office3; 3 % of them change.)
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn meets(
        &self,
        solver: &Solver,
        changed: &[bool],
        moved: &Bvh,
        r: Node,
        s: Node,
        rb: &Aabb,
        sb: &Aabb,
    ) -> bool {
        if !extent_meets_any(rb, sb, std::slice::from_ref(&self.all))
            || !extent_meets_any(rb, sb, &self.boxes)
        {
            return false;
        }
        let shaft = Shaft::between(rb, sb);
        if !self.boxes.iter().any(|b| shaft.overlaps(b)) || !moved.meets_shaft(&shaft) {
            return false;
        }
        if solver.samples_may_change(r, changed) || solver.samples_may_change(s, changed) {
            return true;
        }
        match solver.ray_hull(r, s) {
            Some(hull) => moved.meets_hull(&hull, [u32::MAX; 2]),
            None => true,
        }
    }
}
