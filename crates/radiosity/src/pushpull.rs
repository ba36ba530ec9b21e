//! Push–pull over each side's quadtree (constant basis): irradiance is pushed down and
//! added level by level, reflectance and emission apply at the leaves only, and
//! radiosity is pulled up as the area-weighted mean of the children [HSA91; SILL95
//! §III-A].

use crate::cluster::ClusterId;
use crate::element::Element;
use crate::link::{Link, Node};
use crate::params::Method;
use crate::report::EnergyBalance;
use crate::solver::Solver;

/// Accumulators of one push–pull pass.
#[derive(Default)]
struct Acc {
    received: [f64; 3],
    reflected: [f64; 3],
    delta: f64,
    total: f64,
}

/// `PushPull(p, H_down)`: a leaf takes `B = E + ρ s (H_down + H_p)`; an inner node takes
/// `B = Σ_c (A_c / A_p) PushPull(c, H_down + H_p)`. `s` is the leaf's row scale, 1
/// unless its reflected row sum exceeds [`crate::ROW_SUM_LIMIT`].
fn push_pull(
    el: &mut [Element],
    row_scale: &[f32],
    id: u32,
    down: [f32; 3],
    rho: [f32; 3],
    e: [f32; 3],
    acc: &mut Acc,
) -> [f32; 3] {
    let n = el[id as usize];
    let irr = [down[0] + n.h[0], down[1] + n.h[1], down[2] + n.h[2]];
    let b = if n.is_leaf() {
        let sc = row_scale.get(id as usize).copied().unwrap_or(1.0);
        let irr = irr.map(|h| h * sc);
        let b = [
            e[0] + rho[0] * irr[0],
            e[1] + rho[1] * irr[1],
            e[2] + rho[2] * irr[2],
        ];
        let a = n.polygon.area as f64;
        for c in 0..3 {
            acc.received[c] += a * irr[c] as f64;
            acc.reflected[c] += a * (rho[c] * irr[c]) as f64;
            acc.delta += a * (b[c] - n.b[c]).abs() as f64;
            acc.total += a * b[c].abs() as f64;
        }
        b
    } else {
        let mut b = [0.0f32; 3];
        let inv = 1.0 / n.polygon.area;
        for c in n.children() {
            let cb = push_pull(el, row_scale, c, irr, rho, e, acc);
            let w = el[c as usize].polygon.area * inv;
            for k in 0..3 {
                b[k] += w * cb[k];
            }
        }
        b
    };
    el[id as usize].b = b;
    b
}

/// Push–pull with the linear basis ([`crate::basis`]): irradiance coefficients are
/// pushed with the exact two-scale filters `P_c`, `B = E + ρ s H` applies per coefficient
/// at the leaves (`E` is constant: it only enters `b₀`), and radiosity is pulled with
/// `b_p = Σ_c (A_c/A_p) P_cᵀ b_c`.
#[allow(clippy::too_many_arguments)]
fn push_pull_linear(
    el: &mut [Element],
    row_scale: &[f32],
    id: u32,
    m: [f32; 2],
    down: [[f32; 3]; 3],
    rho: [f32; 3],
    e: [f32; 3],
    acc: &mut Acc,
) -> [[f32; 3]; 3] {
    let n = el[id as usize];
    let own = [n.h, n.h_lin[0], n.h_lin[1]];
    let mut irr = down;
    for i in 0..3 {
        for c in 0..3 {
            irr[i][c] += own[i][c];
        }
    }
    let b = if n.is_leaf() {
        let sc = row_scale.get(id as usize).copied().unwrap_or(1.0);
        let mut b = [[0.0f32; 3]; 3];
        for i in 0..3 {
            for c in 0..3 {
                b[i][c] = rho[c] * sc * irr[i][c];
            }
        }
        for c in 0..3 {
            b[0][c] += e[c];
        }
        let a = n.polygon.area as f64;
        for c in 0..3 {
            let h0 = sc * irr[0][c];
            acc.received[c] += a * h0 as f64;
            acc.reflected[c] += a * (rho[c] * h0) as f64;
            acc.delta += a * (b[0][c] - n.b[c]).abs() as f64;
            acc.total += a * b[0][c].abs() as f64;
        }
        b
    } else {
        // On the elements' own functions (means `m`, [`crate::basis::element_basis`]), so
        // that a quad's taper moves no power between b₀ and b₁, b₂: Σ A_c h₀_c = A_p h₀_p.
        let p = crate::basis::push_matrices(n.polygon.is_triangle());
        let mut z = [[0.0f32; 3]; 3];
        let inv = 1.0 / n.polygon.area;
        for (k, c) in n.children().enumerate() {
            let mc = crate::basis::mean_offsets(&el[c as usize].polygon);
            let child_down = crate::basis::push_element(&p[k], m, mc, &irr);
            let cb = push_pull_linear(el, row_scale, c, mc, child_down, rho, e, acc);
            let w = el[c as usize].polygon.area * inv;
            crate::basis::pull_add_element(&p[k], mc, &cb, w, &mut z);
        }
        crate::basis::pull_finish(m, &z)
    };
    let node = &mut el[id as usize];
    node.b = b[0];
    node.b_lin = [b[1], b[2]];
    b
}

/// Links per block of the Gauss–Seidel sweep (see [`Solver::gather_and_push_pull`]).
const GS_BLOCK_LINKS: usize = 8192;

impl Solver {
    fn push_pull_side(&mut self, side: usize, acc: &mut Acc) {
        let s = &self.sides[side];
        let (rho, e) = (s.rho, s.e);
        let root = self.side_info[side].root.0;
        if self.settings.basis == crate::Basis::Linear {
            let m = crate::basis::mean_offsets(&self.elements.elements[root as usize].polygon);
            push_pull_linear(
                &mut self.elements.elements,
                &self.rows.scale,
                root,
                m,
                [[0.0; 3]; 3],
                rho,
                e,
                acc,
            );
            return;
        }
        push_pull(
            &mut self.elements.elements,
            &self.rows.scale,
            root,
            [0.0; 3],
            rho,
            e,
            acc,
        );
    }

    /// [`Solver::push_pull_side`], then the side's changes are noted for selective
    /// gathering ([`crate::selective`]).
    fn push_pull_noted(&mut self, side: usize, acc: &mut Acc) {
        let root = self.side_info[side].root.0;
        let old = self.elements.elements[root as usize].b;
        self.push_pull_side(side, acc);
        let area = self.elements.elements[root as usize].polygon.area;
        let delta = self.settings.tolerance * self.settings.regather;
        self.gather.cache.note_side(
            &self.elements.elements,
            &self.clusters.clusters,
            side,
            root,
            area,
            old,
            delta,
        );
    }

    /// Sizes the selective-gathering state to the current arenas.
    pub(crate) fn ensure_gather_cache(&mut self) {
        let mut cache = std::mem::take(&mut self.gather.cache);
        cache.ensure(
            &self.elements.elements,
            || {
                (0..self.clusters.clusters.len())
                    .map(|c| {
                        self.clusters
                            .sides_of(crate::cluster::ClusterId(c as u32))
                            .iter()
                            .map(|&s| {
                                let e = self.elements.get(self.side_info[s as usize].root);
                                e.polygon.area * e.b.iter().sum::<f32>()
                            })
                            .sum()
                    })
                    .collect()
            },
            || self.cluster_parents(),
        );
        self.gather.cache = cache;
    }

    /// Gather and push–pull (Jacobi or Gauss–Seidel, [`Method`]); sets the residual and
    /// returns the energy balance.
    pub(crate) fn gather_and_push_pull(&mut self, residual: &mut f32) -> EnergyBalance {
        let mut bal = EnergyBalance::default();
        for (i, s) in self.sides.iter().enumerate() {
            let a = self.side_info[i].area as f64;
            let b = self.elements.elements[i].b;
            for c in 0..3 {
                bal.emitted[c] += a * s.e[c] as f64;
                bal.leaving_before[c] += a * b[c] as f64;
            }
        }
        // Point lights emit their flux; distant lights what their links deliver.
        let mut light_flux = [0.0f64; 3];
        for l in &self.lights {
            if let crate::input::Source::Point(p) = l {
                for c in 0..3 {
                    light_flux[c] += p.flux[c] as f64;
                }
            }
        }
        for l in &self.light_links {
            if let crate::input::Source::Distant(d) = &self.lights[l.light as usize] {
                let a = self.elements.get(l.receiver).polygon.area as f64 * l.k as f64;
                for c in 0..3 {
                    light_flux[c] += a * d.illuminance[c] as f64;
                }
            }
        }
        for c in 0..3 {
            bal.emitted[c] += light_flux[c];
        }
        for e in &mut self.elements.elements {
            e.h = [0.0; 3];
            e.h_lin = [[0.0; 3]; 2];
        }
        self.ensure_gather_cache();
        self.gather.cache.fresh_links = 0;
        self.gather_lights();
        let mut acc = Acc::default();
        match self.settings.method {
            Method::Jacobi => {
                self.gather_cluster_receivers();
                self.gather_element_range(self.order.cluster_links_end as usize, self.links.len());
                self.gather.cache.step += 1;
                for side in 0..self.sides.len() {
                    self.push_pull_noted(side, &mut acc);
                    self.sync_surface(side);
                }
            }
            Method::GaussSeidel => {
                self.gather_cluster_receivers();
                self.gather.cache.step += 1;
                // By decreasing view importance when set (`Solver::set_view_importance`).
                let order = std::mem::take(&mut self.view.sweep_order);
                let n = self.sides.len();
                let side_at = |k: usize| {
                    if order.len() == n {
                        order[k] as usize
                    } else {
                        k
                    }
                };
                // Blocks of consecutive sides of the sweep, up to `GS_BLOCK_LINKS` links:
                // a block gathers in parallel (Jacobi inside it: its sides read each
                // other's radiosity from before the block), then pushes and pulls side by
                // side (Gauss–Seidel from block to block). One side per block is the
                // plain sweep; a block is a hundredth of office3's sides or less.
                let mut k = 0;
                while k < n {
                    let start = k;
                    let mut links = 0usize;
                    while k < n {
                        let m: usize = self
                            .side_link_ranges(side_at(k))
                            .iter()
                            .map(|&(a, b)| b - a)
                            .sum();
                        if k > start && links + m > GS_BLOCK_LINKS {
                            break;
                        }
                        links += m;
                        k += 1;
                    }
                    let block: Vec<(usize, usize)> = (start..k)
                        .flat_map(|j| self.side_link_ranges(side_at(j)))
                        .filter(|&(a, b)| a < b)
                        .collect();
                    self.gather_element_ranges(&block);
                    self.gather.cache.step += 1;
                    for j in start..k {
                        let side = side_at(j);
                        self.push_pull_noted(side, &mut acc);
                        self.sync_surface(side);
                    }
                }
                self.view.sweep_order = order;
            }
        }
        let area: f64 = self.side_info.iter().map(|s| s.area as f64).sum();
        if area > 0.0 {
            self.gather.cache.mean_b = (acc.total / area) as f32;
        }
        *residual = if acc.total > 0.0 {
            (acc.delta / acc.total) as f32
        } else {
            0.0
        };
        self.gather.h_gathered = true;
        bal.received = acc.received;
        bal.reflected = acc.reflected;
        let mut ratio = 0.0f64;
        for c in 0..3 {
            bal.absorbed[c] = acc.received[c] - acc.reflected[c];
            let avail = bal.leaving_before[c] + light_flux[c];
            if avail > 0.0 {
                ratio = ratio.max(acc.received[c] / avail);
            }
        }
        bal.transfer_ratio = ratio;
        bal
    }
}

/// The deposits of one run of links on its receiving cluster's surfaces (the local
/// pass of [`Solver::gather_and_push_pull_local`]).
enum Deposits {
    /// Not needed: the cluster is above no dirty side.
    None,
    /// Those cached for cluster `k` ([`crate::selective::GatherCache::c_h`]).
    Cached(usize),
    /// Computed now.
    Fresh(Vec<[f32; 3]>),
    /// Cached, corrected by the links an update changed.
    Corrected(Vec<[f32; 3]>),
}

/// What an update tells its first updated solution
/// ([`Solver::gather_and_push_pull_local`]).
pub(crate) struct Moved<'a> {
    /// Per cluster: it contains a moved surface.
    pub clusters: &'a [bool],
    /// The links the update changed in place, as they were, by position.
    pub before: &'a [crate::update::scan::Before],
    /// The update's changes for a first solution by differences ([`crate::delta`]).
    pub deltas: Option<&'a crate::delta::Deltas>,
}

#[cfg(test)]
thread_local! {
    /// Tests: no correction — every cluster whose links changed gathers them all again.
    pub(crate) static EXACT_FIRST_UPDATE: std::cell::Cell<bool> =
        const { std::cell::Cell::new(false) };
}

/// Tests: the first updated solution corrects no cluster ([`EXACT_FIRST_UPDATE`]).
fn exact_first_update() -> bool {
    #[cfg(test)]
    return EXACT_FIRST_UPDATE.with(|e| e.get());
    #[cfg(not(test))]
    false
}

impl Solver {
    /// A local Gauss–Seidel pass over the `dirty` sides only (the first
    /// updated solution after a change): their irradiance is gathered again from every
    /// link that reaches them — element links of their ranges, cluster-receiver links
    /// (depositing on the dirty sides only) and point-light links — with the current
    /// radiosity of all sources, and they are pushed and pulled. The other sides keep
    /// their values. Exact for the first bounce of the change; the next global
    /// iterations carry its indirect light. Links must be sorted. Returns the sides done.
    ///
    /// `tail`: the ranges of links an update appended and sorted apart
    /// ([`Solver::sort_appended`]), gathered with the sorted ones; empty when every link
    /// is sorted.
    ///
    /// A receiver of a dirty side reuses its last gather when it still holds
    /// ([`crate::selective`]); `moved` (after an update) relaxes that to "the same links"
    /// for an element, "the same links, no moved surface" for a cluster: the change of
    /// the sources since that gather is the indirect light the next iterations bring
    /// (and that of a source cluster by the moved surfaces inside it is second order).
    /// A cluster whose links the update changed in place corrects its cached deposits by
    /// the difference of the changed links (`Moved::before`) instead of gathering all its
    /// links again: a lamp's few links into a room's clusters.
    ///
    /// After an update whose `h` are their links' gathers ([`Solver::h_gathered`],
    /// `Moved::deltas`), only the sides that moved or changed otherwise
    /// (`Deltas::full`) gather again; every other receiver of a changed link takes its
    /// difference ([`crate::delta`]), and the dirty ones among them are pushed and
    /// pulled. Returns the sides done, the clusters corrected and the links applied by
    /// differences.
    pub(crate) fn gather_and_push_pull_local(
        &mut self,
        dirty: &[bool],
        tail: &crate::state::LinkRanges,
        moved: Option<Moved<'_>>,
    ) -> (usize, usize, usize) {
        let n = self.sides.len().min(dirty.len());
        let count = dirty[..n].iter().filter(|&&d| d).count();
        let changes = moved
            .as_ref()
            .and_then(|m| m.deltas)
            .is_some_and(|d| !d.before.is_empty() || !d.new.is_empty());
        let deltas = moved.as_ref().and_then(|m| m.deltas).filter(|_| {
            self.gather.h_gathered
                && !exact_first_update()
                && !crate::delta::gathered_first_update()
        });
        if (count == 0 && !(changes && deltas.is_some())) || self.phi <= 0.0 {
            // Links changed and no side gathered them.
            self.gather.h_gathered &= !changes;
            return (0, 0, 0);
        }
        // Geometry and radiosity may have changed since the last gather.
        self.refresh_surfaces();
        self.ensure_gather_cache();
        let Some(d) = deltas else {
            let corrected = self.regather_local(dirty, tail, moved.as_ref());
            if moved.is_some() {
                // The changed links of the sides not gathered are not in their `h`.
                self.gather.h_gathered = false;
            }
            return (count, corrected, 0);
        };
        // By differences (`crate::delta`): computed with the radiosity before any side
        // is pushed and pulled, the full sides gathered again, then the differences
        // added and the other dirty sides pushed and pulled.
        let diff = self.link_differences(d);
        let full: Vec<bool> = (0..n).map(|s| dirty[s] && d.full[s]).collect();
        let corrected = self.regather_local(&full, tail, moved.as_ref());
        self.apply_differences(diff, &d.full);
        let mut acc = Acc::default();
        for s in (0..n).filter(|&s| dirty[s] && !d.full[s]) {
            self.push_pull_noted(s, &mut acc);
            self.sync_surface(s);
        }
        (count, corrected, d.before.len() + d.new.len())
    }

    /// The gathering pass of [`Solver::gather_and_push_pull_local`] over the `dirty`
    /// sides (the packed surfaces refreshed); returns the clusters corrected.
    fn regather_local(
        &mut self,
        dirty: &[bool],
        tail: &crate::state::LinkRanges,
        moved: Option<&Moved<'_>>,
    ) -> usize {
        let n = self.sides.len().min(dirty.len());
        if !dirty[..n].iter().any(|&d| d) {
            return 0;
        }
        // Reset the dirty sides' irradiance (their whole quadtrees).
        let mut stack = Vec::new();
        for s in (0..n).filter(|&s| dirty[s]) {
            stack.push(self.side_info[s].root.0);
            while let Some(id) = stack.pop() {
                let e = &mut self.elements.elements[id as usize];
                e.h = [0.0; 3];
                e.h_lin = [[0.0; 3]; 2];
                stack.extend(e.children());
            }
        }
        self.gather_lights_into(|s| dirty[s as usize]);
        // Cluster-receiver links reaching a dirty side: the clusters above a dirty side
        // (walked up from the sides), then their links in parallel over fixed chunks,
        // deposits kept for the dirty sides and added in link order (deterministic).
        let nc = self.clusters.clusters.len();
        let mut cluster_dirty = vec![false; nc];
        {
            let parents = self.gather.cache.parents();
            for s in (0..n).filter(|&s| dirty[s]) {
                let mut p = parents.get(nc + s).copied().unwrap_or(u32::MAX);
                while p != u32::MAX && !std::mem::replace(&mut cluster_dirty[p as usize], true) {
                    p = parents[p as usize];
                }
            }
        }
        let parts = self.local_cluster_deposits(&cluster_dirty, tail, moved);
        // Summed per packed surface in run order (deterministic), then added to the
        // dirty sides' roots.
        let mut packed = vec![[0.0f32; 3]; self.gather.surfaces.len()];
        let mut corrected = 0;
        for (lo, part) in &parts {
            let h: &[[f32; 3]] = match part {
                Deposits::None => continue,
                Deposits::Cached(k) => &self.gather.cache.c_h[*k],
                Deposits::Fresh(h) => h,
                Deposits::Corrected(h) => {
                    corrected += 1;
                    h
                }
            };
            for (p, h) in packed[*lo..].iter_mut().zip(h) {
                for c in 0..3 {
                    p[c] += h[c];
                }
            }
        }
        for (k, p) in packed.iter().enumerate() {
            let e = &mut self.elements.elements[self.gather.surfaces.id(k) as usize];
            if dirty[e.side as usize] {
                for c in 0..3 {
                    e.h[c] += p[c];
                }
            }
        }
        // The dirty sides' element links, all at once in parallel (Jacobi among the
        // dirty sides: the first bounce of the change), then push–pull side by side.
        let ranges: Vec<(usize, usize)> = (0..n)
            .filter(|&s| dirty[s])
            .flat_map(|s| {
                let (a, b) = self.order.side_ranges[s];
                let (c, d) = tail.sides.get(s).copied().unwrap_or((0, 0));
                [(a as usize, b as usize), (c as usize, d as usize)]
            })
            .filter(|&(a, b)| a < b)
            .collect();
        self.gather_element_ranges_with(&ranges, moved.is_some());
        self.gather.cache.step += 1;
        let mut acc = Acc::default();
        for s in (0..n).filter(|&s| dirty[s]) {
            self.push_pull_noted(s, &mut acc);
            self.sync_surface(s);
        }
        corrected
    }

    /// The deposits of every run of cluster-receiver links into a cluster above a dirty
    /// side (`cluster_dirty`), in parallel over the runs: cached, corrected by the
    /// update's changed links, or transferred afresh; with the first packed surface of
    /// their cluster. The update's new links (`tail`) are always gathered afresh.
    fn local_cluster_deposits(
        &self,
        cluster_dirty: &[bool],
        tail: &crate::state::LinkRanges,
        moved: Option<&Moved<'_>>,
    ) -> Vec<(usize, Deposits)> {
        let end = (self.order.cluster_links_end as usize).min(self.links.len());
        let (ta, tb) = (tail.clusters.0 as usize, tail.clusters.1 as usize);
        let runs = crate::gather::receiver_runs(&self.links, 0, end);
        let linear = self.settings.basis == crate::Basis::Linear;
        // (Read here: the runs are done on other threads.)
        let exact = exact_first_update();
        {
            use rayon::prelude::*;
            let surfaces = &self.gather.surfaces;
            let (cache, clusters) = (&self.gather.cache, &self.clusters.clusters);
            // The deposits of a run of links into a dirty cluster, on all its surfaces
            // like the full gather (only the dirty sides' are kept below).
            let transfer = |c: ClusterId, run: &[Link]| {
                let acc = self.cluster_deposits(c, run, surfaces);
                Deposits::Fresh(
                    (0..acc[0].len())
                        .map(|k| [acc[0][k], acc[1][k], acc[2][k]])
                        .collect(),
                )
            };
            let corrected = |c: ClusterId, ab: (u32, u32), m: &Moved<'_>| {
                self.corrected_deposits(c, ab, m, exact, linear)
            };
            // The sorted runs, then the update's new links (always gathered afresh).
            let tail_runs = crate::gather::receiver_runs(&self.links, ta, tb.max(ta));
            let cached = runs.iter().map(|&r| (r, true));
            cached
                .chain(tail_runs.iter().map(|&r| (r, false)))
                .collect::<Vec<_>>()
                .par_iter()
                .map(|&((a, b), may_reuse)| {
                    let run = &self.links[a as usize..b as usize];
                    let Node::Cluster(c) = run[0].receiver else {
                        return (0, Deposits::None);
                    };
                    let k = c.0 as usize;
                    if !cluster_dirty[k] {
                        return (0, Deposits::None);
                    }
                    let lo = clusters[k].sides.0 as usize;
                    // The deposits of the last gather still hold when the cluster's
                    // links are the same (`moved`: and none of its surfaces moved; its
                    // sources' changes are second order, as above), or when neither its
                    // links nor its sources changed.
                    let (fp, newest) = cache.key(run, linear.then_some(&self.link_lin[..]));
                    let reuse = may_reuse
                        && match moved {
                            Some(m) => !m.clusters[k] && cache.cluster_same_links(c.0, fp),
                            None => cache.cluster_valid(c.0, fp, newest),
                        };
                    if reuse {
                        return (lo, Deposits::Cached(k));
                    }
                    if let (true, Some(m)) = (may_reuse, moved) {
                        if let Some(h) = corrected(c, (a, b), m) {
                            return (lo, h);
                        }
                    }
                    (lo, transfer(c, run))
                })
                .collect()
        }
    }

    /// A cluster run whose links the update changed in place, the cluster's
    /// surfaces unmoved: when the links before the change are those of its cached
    /// deposits, these plus the changed links' new deposits minus their old ones
    /// (with the sources' current radiosity: the difference is second order, as
    /// above; clamped at zero).
    fn corrected_deposits(
        &self,
        c: ClusterId,
        (a, b): (u32, u32),
        m: &Moved<'_>,
        exact: bool,
        linear: bool,
    ) -> Option<Deposits> {
        let (surfaces, cache) = (&self.gather.surfaces, &self.gather.cache);
        let k = c.0 as usize;
        let before = m.before;
        let changed =
            &before[before.partition_point(|x| x.at < a)..before.partition_point(|x| x.at < b)];
        if changed.is_empty() || m.clusters[k] || exact {
            return None;
        }
        let cached = cache.cluster_cached_fp(c.0)?;
        let run = &self.links[a as usize..b as usize];
        let lin = |l: &Link| linear.then(|| self.stored_k_lin(l)).flatten();
        let mut next = changed.iter().peekable();
        let (old_fp, _) = cache.key_of(run.iter().enumerate().map(|(t, l)| {
            match next.next_if(|x| x.at as usize == a as usize + t) {
                Some(x) => (&x.link, x.k_lin.as_ref()),
                None => (l, lin(l)),
            }
        }));
        if old_fp != cached {
            return None;
        }
        let now = changed.iter().map(|x| &self.links[x.at as usize]);
        let new = self.cluster_deposits_of(c, now, surfaces);
        if new[0].len() != cache.c_h[k].len() {
            return None;
        }
        let old = self.cluster_deposits_of(c, changed.iter().map(|x| &x.link), surfaces);
        let h = cache.c_h[k].iter().enumerate().map(|(j, h)| {
            let d = |ch: usize| (h[ch] + new[ch][j] - old[ch][j]).max(0.0);
            [d(0), d(1), d(2)]
        });
        Some(Deposits::Corrected(h.collect()))
    }
}
