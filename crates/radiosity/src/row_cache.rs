//! The row sums' cluster parts cached per receiver run (see `rows` for how they are made
//! and when they are reused).

/// Per-run sums of the cluster links' unit transfers (module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct RowCache {
    /// Per cluster receiver: fingerprint of its run when last summed (0: none).
    pub(crate) c_fp: Vec<u64>,
    /// Per cluster receiver: that run's unit deposits on its surfaces (slice order).
    pub(crate) c_k: Vec<Vec<f32>>,
    /// Per element receiver: fingerprint of the cluster-source links of its run.
    pub(crate) e_fp: Vec<u64>,
    /// Per element receiver: their unit deposits, summed in link order.
    pub(crate) e_k: Vec<f32>,
    /// Per side: its geometry epoch.
    pub(crate) side_epoch: Vec<u32>,
    /// Per cluster: its geometry epoch.
    pub(crate) cluster_epoch: Vec<u32>,
}

impl RowCache {
    /// Forgets every cached sum.
    pub(crate) fn forget(&mut self) {
        self.c_fp.clear();
        self.e_fp.clear();
    }

    /// After the element arena was compacted: `old_ids[i]` is the old id of new element
    /// `i`; every per-element sum follows its element (the fingerprints name elements by
    /// their stable ids, [`crate::selective::GatherCache::uid`]).
    /// Elements created since the last sums have none.
    pub(crate) fn remap_elements(&mut self, old_ids: &[u32]) {
        use crate::element::follow_compaction;
        self.e_fp = follow_compaction(&self.e_fp, old_ids, 0);
        self.e_k = follow_compaction(&self.e_k, old_ids, 0.0);
    }

    /// The geometry of `sides` and of `clusters` (flags) changed: their epochs move on,
    /// so every run with an end among them is summed again.
    pub(crate) fn moved(&mut self, sides: &[bool], clusters: &[bool]) {
        self.side_epoch.resize(sides.len(), 0);
        self.cluster_epoch.resize(clusters.len(), 0);
        for (e, _) in self.side_epoch.iter_mut().zip(sides).filter(|(_, &m)| m) {
            *e = e.wrapping_add(1);
        }
        for (e, _) in self
            .cluster_epoch
            .iter_mut()
            .zip(clusters)
            .filter(|(_, &m)| m)
        {
            *e = e.wrapping_add(1);
        }
    }
}
