use glam::Vec3;

use super::form_factor_point_polygon_many;
use crate::geometry::Polygon;
use crate::quadrature::{GaussLegendre, PolygonNodes, MAX_NODES};

/// An element-to-element form factor with what the refinement oracle needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FormFactorEstimate {
    /// `F_rs = (1/A_r) ∫_r ∫_s cosθ cosθ' V/(π r²) dy dx`, visibility included: the
    /// constant-basis coefficient K of Eq. (7) divided by `A_r` (Eq. (9) with
    /// `N_i = A_i`).
    pub f: f32,
    /// Mean visibility in [0, 1] (kernel-weighted fraction of unoccluded shadow rays).
    pub visibility: f32,
    /// Visibility uncertainty in [0, ½]: 0 when every ray agreed, else `min(V, 1 − V)`.
    pub visibility_uncertainty: f32,
    /// Link error estimate with the constant basis, Eq. (11)–(13) of the paper / [BW96
    /// §4.2]: `max(F_max − F, F − F_min)` over the receiver's nodes and vertices, plus
    /// `F · visibility_uncertainty` for partial visibility.
    pub error: f32,
    /// The same over the source: `(A_s/A_r) max_y |F(dy → r) − F̄|` over the source's
    /// nodes and vertices (reciprocity), plus the visibility term.
    pub error_source: f32,
    /// Shadow rays cast.
    pub rays: u32,
}

/// Element-to-element form factor `F_rs`.
///
/// The outer integral over the receiver is Gauss–Legendre cubature of order
/// `receiver_order`; the inner integral over the source at each receiver node `x` is the
/// exact point-to-polygon form factor `F(x)`, bounded everywhere (elements that touch or
/// share an edge give no infinity). If `occluded` is given, `F(x)` is multiplied by the
/// visible fraction of the kernel, measured with one shadow ray from each of the
/// `source_order²` Gauss–Legendre nodes `y` of the source to `x`:
/// `V(x) = Σ w_y G(x,y) V(x,y) / Σ w_y G(x,y)`. `occluded(from, to)` must exclude the two
/// end polygons and shorten the segment at both ends. With `near_order`, element pairs
/// closer than half their size (touching, adjacent) get the unoccluded mean from that
/// higher-order rule, the low-order visibility ratio applied to it.
pub fn form_factor_polygon_polygon(
    receiver: &Polygon,
    source: &Polygon,
    receiver_order: &GaussLegendre,
    source_order: &GaussLegendre,
    near_order: Option<&GaussLegendre>,
    occluded: Option<&dyn Fn(Vec3, Vec3) -> bool>,
) -> FormFactorEstimate {
    with_scratch(|s| {
        let (r, o) = (receiver_order, source_order);
        estimate(s, receiver, source, r, o, near_order, occluded, None)
    })
}

/// [`form_factor_polygon_polygon`] plus the linear-basis coefficients
/// `K_ij = (1/A_r) ∫_r ∫_s φᵢ(x) φⱼ(y) G(x, y) V(x, y) dy dx` ([`crate::basis`]; `K_00`
/// is `f`), returned row-major without `K_00` (`K_01, K_02, K_10, …, K_22`). The inner
/// integral of `φⱼ G V` is the exact unoccluded `F(x)` times the kernel-weighted mean of
/// `φⱼ V` over the source's shadow-ray nodes (the same ratio that gives `V(x)` for
/// `j = 0`); the outer one is the receiver cubature weighted by `φᵢ(x)`.
pub fn form_factor_polygon_polygon_linear(
    receiver: &Polygon,
    source: &Polygon,
    receiver_order: &GaussLegendre,
    source_order: &GaussLegendre,
    near_order: Option<&GaussLegendre>,
    occluded: Option<&dyn Fn(Vec3, Vec3) -> bool>,
) -> (FormFactorEstimate, [f32; 8]) {
    let mut k = [0.0f32; 8];
    let e = with_scratch(|s| {
        let (r, o) = (receiver_order, source_order);
        estimate(
            s,
            receiver,
            source,
            r,
            o,
            near_order,
            occluded,
            Some(&mut k),
        )
    });
    (e, k)
}

/// The node sets and per-node values of one evaluation, kept per thread: their arrays
/// hold up to [`MAX_NODES`], and zeroing and copying ~15 kB for every element pair was 5 %
/// of office3's first iteration.
struct Scratch {
    rn: PolygonNodes,
    sn_all: PolygonNodes,
    hi: PolygonNodes,
    phi_s: [[f32; 3]; MAX_NODES],
    f_nodes: [f32; MAX_NODES],
    f_hi: [f32; MAX_NODES],
    ys: [Vec3; MAX_NODES + 4],
    f_ys: [f32; MAX_NODES + 4],
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Box<Scratch>> = std::cell::RefCell::new(Box::new(Scratch {
        rn: PolygonNodes::default(),
        sn_all: PolygonNodes::default(),
        hi: PolygonNodes::default(),
        phi_s: [[0.0; 3]; MAX_NODES],
        f_nodes: [0.0; MAX_NODES],
        f_hi: [0.0; MAX_NODES],
        ys: [Vec3::ZERO; MAX_NODES + 4],
        f_ys: [0.0; MAX_NODES + 4],
    }));
}

/// Runs `f` with this thread's scratch space.
fn with_scratch<T>(f: impl FnOnce(&mut Scratch) -> T) -> T {
    SCRATCH.with(|cell| f(&mut cell.borrow_mut()))
}

#[allow(clippy::too_many_arguments)]
fn estimate(
    scratch: &mut Scratch,
    receiver: &Polygon,
    source: &Polygon,
    receiver_order: &GaussLegendre,
    source_order: &GaussLegendre,
    near_order: Option<&GaussLegendre>,
    occluded: Option<&dyn Fn(Vec3, Vec3) -> bool>,
    linear: Option<&mut [f32; 8]>,
) -> FormFactorEstimate {
    if receiver.area <= 0.0 || source.area <= 0.0 {
        return FormFactorEstimate::default();
    }
    let Scratch {
        rn,
        sn_all,
        hi,
        phi_s,
        f_nodes,
        f_hi,
        ys,
        f_ys,
    } = scratch;
    rn.fill(receiver, receiver_order);
    sn_all.fill(source, source_order);
    let (rn, sn_all) = (&*rn, &*sn_all);
    let sn = (occluded.is_some() || linear.is_some()).then_some(sn_all);
    let stri = source.is_triangle();
    // Linear basis: source functions at the source nodes, sums of φᵢ(x) F(x) Rⱼ(x).
    if linear.is_some() {
        let ms = crate::basis::mean_offsets(source);
        for (k, st) in sn_all.st[..sn_all.len].iter().enumerate() {
            phi_s[k] = crate::basis::element_basis(stri, ms, st[0], st[1]);
        }
    }
    let KernelSums {
        kij,
        sum,
        mut fmin,
        mut fmax,
        sum_unoccluded,
        unsampled,
        vis_num,
        vis_den,
        any_visible,
        any_blocked,
        rays,
    } = sample_receiver(
        receiver,
        source,
        rn,
        sn,
        phi_s,
        f_nodes,
        occluded,
        linear.is_some(),
    );
    let to_source = |xs: &[Vec3], out: &mut [f32]| {
        form_factor_point_polygon_many(xs, receiver.normal, source.verts(), source.normal, out)
    };
    let mut f = (sum / receiver.area as f64) as f32;
    let f_raw = f;
    // Near (touching or adjacent) elements: the outer integrand varies fast near the
    // contact, so the unoccluded mean is recomputed with a high-order rule (analytic inner
    // integral, no rays) and the low-order visibility ratio applied to it.
    let near = near_order.filter(|n| n.order > receiver_order.order && is_near(receiver, source));
    // A pair with every ray blocked (a third of office3's) has nothing to correct.
    let near = near.filter(|_| f > 0.0 && (vis_den <= 0.0 || vis_num > 0.0));
    if let Some(near) = near {
        hi.fill(receiver, near);
        to_source(&hi.p[..hi.len], &mut f_hi[..hi.len]);
        let fhi: f64 = hi.w[..hi.len]
            .iter()
            .zip(&f_hi[..hi.len])
            .map(|(w, f)| (w * f) as f64)
            .sum();
        let fhi = (fhi / receiver.area as f64) as f32;
        let ratio = if vis_den > 0.0 {
            (vis_num / vis_den) as f32
        } else {
            1.0
        };
        let f_low_unoccluded = if ratio > 0.0 { f / ratio } else { 0.0 };
        if f_low_unoccluded > 0.0 {
            let corrected = fhi * ratio;
            fmin *= corrected / f.max(f32::MIN_POSITIVE);
            fmax *= corrected / f.max(f32::MIN_POSITIVE);
            f = corrected;
        }
    }
    // The kernel's extremes are often at the receiver's boundary (contacts, corners): the
    // spread also looks at the receiver's vertices, unoccluded form factor scaled by the
    // mean visibility.
    let vmean = if vis_den > 0.0 {
        (vis_num / vis_den) as f32
    } else {
        1.0
    };
    if vmean > 0.0 {
        let mut f_verts = [0.0f32; 4];
        to_source(receiver.verts(), &mut f_verts);
        for fv in &f_verts[..receiver.verts().len()] {
            let fv = fv * vmean;
            fmin = fmin.min(fv);
            fmax = fmax.max(fv);
        }
    } else {
        // Every ray blocked: the vertices' values are all 0 (form factors are finite).
        fmin = fmin.min(0.0);
        fmax = fmax.max(0.0);
    }
    // Source side, by reciprocity.
    let dev_s = source_deviation(receiver, source, sn_all, ys, f_ys, f, vmean);
    let error_source = dev_s * source.area / receiver.area;
    let visibility = if vis_den > 0.0 {
        (vis_num / vis_den) as f32
    } else {
        1.0
    };
    let vu = if any_visible && any_blocked {
        visibility.min(1.0 - visibility)
    } else {
        0.0
    };
    // Every ray blocked proves little with few rays (a small gap may let light through):
    // the link stays, with the unoccluded form factor over the ray count as its error, so
    // that the oracle refines it while it matters (SPLASH-2's V_err = 1/N).
    let blocked = if rays > 0 && !any_visible {
        (sum_unoccluded / receiver.area as f64) as f32 / rays as f32
    } else {
        0.0
    };
    let blocked = blocked + (unsampled / receiver.area as f64) as f32;
    if let Some(k) = linear {
        // The near-pair correction of `f` scales every coefficient alike.
        let scale = if f_raw > 0.0 { f / f_raw } else { 0.0 };
        let inv = scale as f64 / receiver.area as f64;
        let mut n = 0;
        for (i, row) in kij.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                if i + j > 0 {
                    k[n] = (v * inv) as f32;
                    n += 1;
                }
            }
        }
    }
    FormFactorEstimate {
        f,
        visibility,
        visibility_uncertainty: vu,
        error: (fmax - f).max(f - fmin).max(0.0) + f * vu + blocked,
        error_source: error_source + f * vu + blocked,
        rays,
    }
}

/// Source side, by reciprocity: the receiver's mean irradiance gets `k(y) = F(dy → r)/A_r`
/// from each source point `y` (the source nodes `sn` and vertices); its deviation from
/// uniform, `max_y |F(dy → r) − A_r F/A_s|` (times `A_s/A_r` by the caller), bounds the
/// error of gathering a source whose radiosity varies, and says which end to split.
fn source_deviation(
    receiver: &Polygon,
    source: &Polygon,
    sn_all: &PolygonNodes,
    ys: &mut [Vec3; MAX_NODES + 4],
    f_ys: &mut [f32; MAX_NODES + 4],
    f: f32,
    vmean: f32,
) -> f32 {
    let fbar_s = receiver.area * f / source.area;
    let mut dev_s = 0.0f32;
    if vmean > 0.0 {
        let count = sn_all.len + source.verts().len();
        ys[..sn_all.len].copy_from_slice(&sn_all.p[..sn_all.len]);
        ys[sn_all.len..count].copy_from_slice(source.verts());
        form_factor_point_polygon_many(
            &ys[..count],
            source.normal,
            receiver.verts(),
            receiver.normal,
            &mut f_ys[..count],
        );
        for fy in &f_ys[..count] {
            dev_s = dev_s.max((fy * vmean - fbar_s).abs());
        }
    } else {
        // Every ray blocked: each `F(y)` counts 0, and its deviation is `|F̄|`.
        dev_s = fbar_s.abs();
    }
    dev_s
}

/// What one pass over the receiver's nodes sums (`estimate`).
struct KernelSums {
    /// Linear basis: `Σ w φᵢ(x) F(x) Rⱼ(x)`.
    kij: [[f64; 3]; 3],
    /// `Σ w F(x) V(x)`.
    sum: f64,
    /// The smallest `F(x) V(x)` at a node.
    fmin: f32,
    /// The largest.
    fmax: f32,
    /// `Σ w F(x)`, visibility left out.
    sum_unoccluded: f64,
    /// `Σ w F(x)` over nodes that no source node faces (visibility unknown).
    unsampled: f64,
    /// Kernel-weighted visible fraction: numerator.
    vis_num: f64,
    /// Its denominator.
    vis_den: f64,
    /// Some shadow ray got through.
    any_visible: bool,
    /// Some shadow ray was blocked.
    any_blocked: bool,
    /// Shadow rays cast.
    rays: u32,
}

/// `F(x)` from every receiver node `x` to the source (on the four-lane kernel), times
/// its visibility `V(x)` measured with one shadow ray per source node of `sn` (all
/// visible without `occluded`), summed with the node weights.
#[allow(clippy::too_many_arguments)]
fn sample_receiver(
    receiver: &Polygon,
    source: &Polygon,
    rn: &PolygonNodes,
    sn: Option<&PolygonNodes>,
    phi_s: &[[f32; 3]; MAX_NODES],
    f_nodes: &mut [f32; MAX_NODES],
    occluded: Option<&dyn Fn(Vec3, Vec3) -> bool>,
    linear: bool,
) -> KernelSums {
    let rtri = receiver.is_triangle();
    let mr = if linear {
        crate::basis::mean_offsets(receiver)
    } else {
        [0.0; 2]
    };
    let mut kij = [[0.0f64; 3]; 3];
    let (mut sum, mut fmin, mut fmax) = (0.0f64, f32::INFINITY, 0.0f32);
    let mut sum_unoccluded = 0.0f64;
    let mut unsampled = 0.0f64;
    let (mut vis_num, mut vis_den) = (0.0f64, 0.0f64);
    let (mut any_visible, mut any_blocked) = (false, false);
    let mut rays = 0u32;
    // F(x) from receiver points x to the source, on the four-lane kernel.
    let to_source = |xs: &[Vec3], out: &mut [f32]| {
        form_factor_point_polygon_many(xs, receiver.normal, source.verts(), source.normal, out)
    };
    to_source(&rn.p[..rn.len], &mut f_nodes[..rn.len]);
    for (q, (x, wx)) in rn.iter().enumerate() {
        let mut f = f_nodes[q];
        sum_unoccluded += (wx * f) as f64;
        if let Some(sn) = sn {
            if f > 0.0 {
                let (mut num, mut den, mut cnt, mut vis) = (0.0f32, 0.0f32, 0u32, 0u32);
                let mut num_lin = [0.0f32; 2];
                for (k, (y, wy)) in sn.iter().enumerate() {
                    let d = x - y;
                    let r2 = d.length_squared();
                    let g = (receiver.normal.dot(-d) * source.normal.dot(d)).max(0.0)
                        / (r2 * r2 + f32::MIN_POSITIVE);
                    let w = wy * g;
                    if w <= 0.0 {
                        // Behind one of the planes: no ray, it would weigh nothing (and a
                        // ray that counts as visible would hide that every ray of weight
                        // was blocked, which drops the link: light lost for good when
                        // the occluder moves away).
                        continue;
                    }
                    let visible = match occluded {
                        Some(occ) => {
                            rays += 1;
                            cnt += 1;
                            !occ(y, x)
                        }
                        None => true,
                    };
                    if visible {
                        num += w;
                        vis += 1;
                        num_lin[0] += w * phi_s[k][1];
                        num_lin[1] += w * phi_s[k][2];
                    }
                    den += w;
                }
                if linear {
                    let st = rn.st[q];
                    let phi_r = crate::basis::element_basis(rtri, mr, st[0], st[1]);
                    let r = if den > 0.0 {
                        [
                            if occluded.is_some() { num / den } else { 1.0 },
                            num_lin[0] / den,
                            num_lin[1] / den,
                        ]
                    } else {
                        [0.5, 0.0, 0.0]
                    };
                    for i in 0..3 {
                        for j in 0..3 {
                            kij[i][j] += (wx * phi_r[i] * f * r[j]) as f64;
                        }
                    }
                }
                if occluded.is_none() {
                    sum += (wx * f) as f64;
                    fmin = fmin.min(f);
                    fmax = fmax.max(f);
                    continue;
                }
                let v = if den > 0.0 {
                    num / den
                } else {
                    // No source node faces x although part of the source does (it straddles
                    // x's horizon): visibility unknown, count it as error so the link is
                    // refined while it matters.
                    unsampled += (wx * f) as f64;
                    0.5
                };
                any_visible |= vis > 0;
                any_blocked |= vis < cnt;
                vis_num += (wx * f * v) as f64;
                vis_den += (wx * f) as f64;
                f *= v;
            }
        }
        sum += (wx * f) as f64;
        fmin = fmin.min(f);
        fmax = fmax.max(f);
    }
    KernelSums {
        kij,
        sum,
        fmin,
        fmax,
        sum_unoccluded,
        unsampled,
        vis_num,
        vis_den,
        any_visible,
        any_blocked,
        rays,
    }
}

/// Elements closer than half their larger size (touching, adjacent or nearly so).
fn is_near(a: &Polygon, b: &Polygon) -> bool {
    let (ba, bb) = (a.aabb(), b.aabb());
    let gap = (ba.min - bb.max)
        .max(bb.min - ba.max)
        .max(glam::Vec3::ZERO)
        .length();
    gap <= 0.5 * ba.diagonal().max(bb.diagonal())
}

/// Unoccluded element-to-element form factor by product Gauss–Legendre cubature over
/// both ends, with the bounded kernel of [HSA91]: each source node is a disc of its
/// weight's area `a`, `cosθ cosθ' a / (π r² + a)`, finite where elements touch.
pub fn form_factor_polygon_polygon_cubature(
    receiver: &Polygon,
    source: &Polygon,
    receiver_order: &GaussLegendre,
    source_order: &GaussLegendre,
) -> f32 {
    if receiver.area <= 0.0 {
        return 0.0;
    }
    let rn = PolygonNodes::new(receiver, receiver_order);
    let sn = PolygonNodes::new(source, source_order);
    let mut sum = 0.0f64;
    for (x, wx) in rn.iter() {
        for (y, wy) in sn.iter() {
            let d = y - x;
            let r2 = d.length_squared();
            let r = r2.sqrt();
            if r <= 0.0 {
                continue;
            }
            let c = (receiver.normal.dot(d) / r).max(0.0) * (-source.normal.dot(d) / r).max(0.0);
            sum += (wx * c * wy / (std::f32::consts::PI * r2 + wy)) as f64;
        }
    }
    (sum / receiver.area as f64) as f32
}
